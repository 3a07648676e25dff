"""A policy server speaking openpi's websocket protocol, so openpi clients drive our policies.

Protocol (openpi `openpi_client.websocket_client_policy` / `openpi.serving.websocket_policy_server`):
1. The client connects (`ws://host:port`); the server sends one binary frame, the metadata map.
2. Each binary frame from the client is one msgpack-numpy observation map; a server for several
   embodiments (a checkpoint trained on a mixture) also needs its `"embodiment"` key (our
   addition: openpi clients pass any key through). The server answers with one binary frame `{"actions": [H, J] float32, "server_timing": {"infer_ms",
   "prev_total_ms"}}` (`prev_total_ms`: the previous request's receive-to-send time).
3. A request that cannot be served gets a text frame `error: ...` instead (openpi clients raise
   it as `RuntimeError`) and the connection stays open for the next request. A frame over
   `max_message_bytes` is refused by the websocket layer: close code 1009, and the server goes
   on accepting connections.
`GET /healthz` answers 200 without a websocket handshake (openpi's health check).

One request is inferred at a time (a lock), on the connection's own thread; keep-alive pings
are answered by the websocket library meanwhile, so long CPU inferences do not drop clients.
"""

from __future__ import annotations

import contextlib
import http
import logging
import socket
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from websockets.exceptions import ConnectionClosed
from websockets.sync.server import Request, Response, Server, ServerConnection, serve

from morphformer.errors import MorphformerError, RequestError
from morphformer.serve.observation import ObservationSpec, request_to_observation
from morphformer.serve.wire import packb, unpackb

log = logging.getLogger(__name__)

DEFAULT_MAX_MESSAGE_BYTES = 32 * 2**20  # a few 224x224 cameras are ~0.15 MiB each
LOOPBACK_HOSTS = ("127.0.0.1", "::1", "localhost")
# Frames buffered per connection while one is inferred: openpi clients send one request and wait,
# so a small queue bounds a pipelining client's memory to ~MAX_QUEUED_FRAMES x max_message_bytes.
MAX_QUEUED_FRAMES = 4


class InferencePolicy(Protocol):
    def infer(self, obs: dict, embodiment: str | None = None) -> Any:
        """`{"state", "images", "task"}` of that embodiment -> actions [H, J] (numpy or torch)."""


@dataclass(frozen=True)
class ServedEmbodiment:
    """What one embodiment's requests must contain (`spec`: state width, camera names, see
    `observation.py`) and the (H, J) its replies' `actions` have."""

    spec: ObservationSpec
    action_shape: tuple[int, int]
    joints: tuple[str, ...] = ()

    def describe(self) -> dict:
        return {
            "action_horizon": self.action_shape[0],
            "action_dim": self.action_shape[1],
            "state_dim": self.spec.state_dim,
            "cameras": list(self.spec.cameras),
            "joints": list(self.joints),
        }


class PolicyServer:
    """Serves `policy.infer` over websockets for the given embodiments (name -> ServedEmbodiment);
    `metadata` is sent to each client on connect. With one embodiment its description is the
    metadata's top level and requests need not name it; with several, metadata["embodiments"]
    describes each and every request names its own (`"embodiment"`).
    """

    def __init__(
        self,
        policy: InferencePolicy,
        embodiments: Mapping[str, ServedEmbodiment],
        metadata: dict | None = None,
        max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
    ) -> None:
        if not embodiments:
            raise ValueError("a policy server needs at least one embodiment")
        self.policy = policy
        self.embodiments = dict(embodiments)
        if len(self.embodiments) == 1:
            ((name, served),) = self.embodiments.items()
            described = {"embodiment": name, **served.describe()}
        else:
            described = {"embodiments": {name: served.describe() for name, served in self.embodiments.items()}}
        self.metadata = {
            "server": "morphformer",
            **described,
            "max_message_bytes": max_message_bytes,
            **(metadata or {}),
        }
        self.max_message_bytes = max_message_bytes
        self._infer_lock = threading.Lock()

    def _embodiment_of(self, request: Any) -> str:
        name = request.get("embodiment") if isinstance(request, dict) else None
        if name is None and len(self.embodiments) == 1:
            return next(iter(self.embodiments))
        if name is None:
            raise RequestError(
                f"this server drives {', '.join(self.embodiments)}: add 'embodiment': <one of them> to the request"
            )
        if not isinstance(name, str):
            raise RequestError(
                f"'embodiment' must be a string, one of {', '.join(self.embodiments)}; got {type(name).__name__} {name!r:.80}"
            )
        if name not in self.embodiments:
            raise RequestError(f"'embodiment' {name!r} is not served here; choose from {', '.join(self.embodiments)}")
        return name

    def infer(self, request: Any) -> dict:
        """One decoded request -> the reply map; raises `MorphformerError` for a bad request."""
        name = self._embodiment_of(request)
        served = self.embodiments[name]
        obs = request_to_observation(request, served.spec)
        with self._infer_lock:
            start = time.perf_counter()
            actions = self.policy.infer(obs, embodiment=name)
            infer_ms = (time.perf_counter() - start) * 1e3
        actions = np.asarray(actions.detach().cpu() if hasattr(actions, "detach") else actions, dtype=np.float32)
        if actions.shape != served.action_shape or not np.isfinite(actions).all():
            raise RuntimeError(
                f"policy returned actions of shape {actions.shape} (all finite: {np.isfinite(actions).all()}); "
                f"expected finite {served.action_shape}"
            )
        return {"actions": actions, "server_timing": {"infer_ms": infer_ms}}

    def _reply(self, message: bytes | str, prev_total_ms: float | None) -> bytes | str:
        try:
            if isinstance(message, str):
                raise RequestError("send observations as binary msgpack frames, not text")
            reply = self.infer(unpackb(message))
            if prev_total_ms is not None:
                reply["server_timing"]["prev_total_ms"] = prev_total_ms
            return packb(reply)
        except MorphformerError as err:
            return f"error: {err}"
        except Exception as err:  # a bug or a policy failure: report it, keep serving
            log.exception("inference failed")
            return f"error: internal server error ({type(err).__name__}: {err})"

    def _handle(self, connection: ServerConnection) -> None:
        peer = connection.remote_address
        log.info("client %s connected", peer)
        prev_total_ms = None
        try:
            connection.send(packb(self.metadata))
            for message in connection:
                start = time.perf_counter()
                connection.send(self._reply(message, prev_total_ms))
                prev_total_ms = (time.perf_counter() - start) * 1e3
        except ConnectionClosed:
            pass
        log.info("client %s disconnected (code %s)", peer, connection.close_code)

    def make_server(self, host: str = "127.0.0.1", port: int = 8000, sock: socket.socket | None = None) -> Server:
        """A websocket server on (host, port), or on `sock`, a socket already listening."""
        if sock is not None:
            host = sock.getsockname()[0]
        if host not in LOOPBACK_HOSTS:
            log.warning(
                "binding %s: the policy server has no authentication; anyone who can reach this address can drive it",
                host,
            )
        where = {"sock": sock} if sock is not None else {"host": host, "port": port}
        return serve(
            self._handle,
            **where,
            compression=None,
            max_size=self.max_message_bytes,
            max_queue=MAX_QUEUED_FRAMES,
            process_request=_health_check,
        )

    @contextlib.contextmanager
    def running(self, host: str = "127.0.0.1", port: int = 0) -> Iterator[tuple[str, int]]:
        """Serve on a background thread (tests, benchmarks); yields the bound (host, port)."""
        server = self.make_server(host, port)
        thread = threading.Thread(target=server.serve_forever, name="policy-server", daemon=True)
        thread.start()
        try:
            yield server.socket.getsockname()[:2]
        finally:
            server.shutdown()
            thread.join(timeout=10)


def _health_check(connection: ServerConnection, request: Request) -> Response | None:
    if request.path == "/healthz":
        return connection.respond(http.HTTPStatus.OK, "OK\n")
    return None


def policy_server_for(
    checkpoint: str,
    device: str | None = None,
    embodiment: str | None = None,
    max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
) -> PolicyServer:
    """A `morphformer train` checkpoint -> a PolicyServer for `embodiment`, or for every
    embodiment it was trained on (one model in memory; requests name theirs).

    The request's cameras are the dataset camera names the checkpoint was trained with (its
    `cameras` mapping; the image-slot names where the mapping is empty), base camera first.
    """
    import torch

    from morphformer.policy import load_policy

    device = device or ("cuda" if torch.cuda.is_available() else "cpu")
    policy = load_policy(checkpoint, device=device, embodiment=embodiment)
    names = [embodiment] if embodiment else list(policy.embodiments)
    served = {}
    for name in names:
        emb = policy.embodiments[name]
        cameras = tuple(policy.transform.cameras.get(name) or policy.transform.image_slots)
        spec = ObservationSpec(state_dim=policy.transform.norm_stats[name].state.dim, cameras=cameras)
        served[name] = ServedEmbodiment(spec, (policy.model.config.horizon, emb.num_joints), tuple(emb.joint_names))
    return PolicyServer(policy, served, {"checkpoint_step": policy.step}, max_message_bytes)
