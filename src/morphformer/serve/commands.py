"""`morphformer serve --checkpoint DIR [--host 127.0.0.1] [--port 8000]`."""

from __future__ import annotations

import argparse
import logging

from morphformer.serve.server import DEFAULT_MAX_MESSAGE_BYTES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", required=True, help="checkpoint directory written by `morphformer train`")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default: loopback only; the server has no authentication)")
    parser.add_argument("--port", type=int, default=8000, help="TCP port (default: 8000, openpi's; 0 picks a free one)")
    parser.add_argument("--embodiment", default=None,
                        help="serve only this embodiment (default: every one the checkpoint was trained on; "
                             "with several, each request names its own with 'embodiment')")  # fmt: skip
    parser.add_argument("--device", default=None, help="torch device for inference (default: cuda if available, else cpu)")
    parser.add_argument(
        "--max-message-mb", type=float, default=DEFAULT_MAX_MESSAGE_BYTES / 2**20,
        help="largest request accepted, in MiB; bigger frames close the connection with code 1009",
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from morphformer.serve.server import policy_server_for

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    server = policy_server_for(args.checkpoint, args.device, args.embodiment, max_message_bytes=int(args.max_message_mb * 2**20))
    with server.make_server(args.host, args.port) as websocket_server:
        port = websocket_server.socket.getsockname()[1]
        print(f"serving {args.checkpoint} on ws://{args.host}:{port} (metadata: {server.metadata})", flush=True)
        websocket_server.serve_forever()
    return 0
