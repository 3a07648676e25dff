"""`morphformer serve --checkpoint DIR [--host 127.0.0.1] [--port 8000] [--seed S]`."""

from __future__ import annotations

import argparse
import logging
import math
import socket
from pathlib import Path

from morphformer.serve.server import DEFAULT_MAX_MESSAGE_BYTES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", required=True, help="checkpoint directory written by `morphformer train`")
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to bind (default: loopback only; the server has no authentication)"
    )
    parser.add_argument("--port", type=int, default=8000, help="TCP port (default: 8000, openpi's; 0 picks a free one)")
    parser.add_argument(
        "--embodiment",
        default=None,
        help="serve only this embodiment (default: every one the checkpoint was trained on; "
        "with several, each request names its own with 'embodiment')",
    )
    parser.add_argument(
        "--device", default=None, help="torch device for inference (default: cuda if available, else cpu)"
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the sampling noise for requests without their own 'seed' (default: fresh noise); "
        "with a seed, the same request gives the same actions",
    )
    parser.add_argument(
        "--max-message-mb",
        type=float,
        default=DEFAULT_MAX_MESSAGE_BYTES / 2**20,
        help="largest request accepted, in MiB; bigger frames close the connection with code 1009",
    )


def check_arguments(args: argparse.Namespace) -> int:
    """Flag values, before anything is loaded; returns the message size limit in bytes."""
    from morphformer.errors import ConfigError

    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port {args.port}: give a TCP port in 0..65535 (0 picks a free one)")
    if not math.isfinite(args.max_message_mb) or args.max_message_mb <= 0 or int(args.max_message_mb * 2**20) < 1:
        raise ConfigError(
            f"--max-message-mb {args.max_message_mb:g}: give a size > 0 in MiB (default {DEFAULT_MAX_MESSAGE_BYTES / 2**20:g})"
        )
    if args.seed is not None and not 0 <= args.seed < 2**63:
        raise ConfigError(f"--seed {args.seed}: give an integer in [0, 2**63)")
    return int(args.max_message_mb * 2**20)


def listen(host: str, port: int) -> socket.socket:
    """The server's listening socket, bound now: a port in use fails in milliseconds, not after the model load."""
    from morphformer.errors import ConfigError

    try:
        return socket.create_server((host, port), family=socket.AF_INET6 if ":" in host else socket.AF_INET)
    except OSError as err:
        reason = err.strerror or str(err)
        raise ConfigError(
            f"cannot listen on {host}:{port} ({reason}); pick another --port (0 picks a free one) "
            "or stop the process that holds it"
        ) from err


def run(args: argparse.Namespace) -> int:
    from morphformer.serve.server import policy_server_for
    from morphformer.train.checkpoint import resolve_checkpoint

    max_message_bytes = check_arguments(args)
    resolve_checkpoint(Path(args.checkpoint))  # a wrong folder fails before the port is taken
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    with listen(args.host, args.port) as sock:
        server = policy_server_for(args.checkpoint, args.device, args.embodiment, max_message_bytes, args.seed)
        with server.make_server(sock=sock) as websocket_server:
            port = websocket_server.socket.getsockname()[1]
            print(f"serving {args.checkpoint} on ws://{args.host}:{port} (metadata: {server.metadata})", flush=True)
            websocket_server.serve_forever()
    return 0
