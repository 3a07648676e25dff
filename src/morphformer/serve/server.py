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
`GET /healthz` answers 200 without a websocket handshake (openpi's health check), on the
connection's own thread: it never waits on inference.

One request is inferred at a time (a lock), on the connection's own thread; keep-alive pings
are answered by the websocket library meanwhile, so long CPU inferences do not drop clients.
Fairness under load:
- a request whose client has gone (closed or disconnected while it waited) is not run;
- at most `max_pending` requests wait or run at once; one more gets an immediate `error: busy ...`
  reply (the client retries);
- at most `max_connections` connections are open; one more is closed at once with code 1013
  ("try again later");
- an error reply is at most `MAX_ERROR_CHARS` characters (a 1 MiB field is not echoed back).
Sampling noise is seeded by the request's `"seed"` (an int >= 0), else by the server's `seed`,
else drawn fresh: with a seed, the same request gives the same actions.
"""

from __future__ import annotations

import contextlib
import http
import logging
import socket
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from websockets.exceptions import ConnectionClosed
from websockets.protocol import State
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
DEFAULT_MAX_PENDING = 8  # requests waiting for (or in) inference, over all connections
DEFAULT_MAX_CONNECTIONS = 64
MAX_ERROR_CHARS = 500
CLOSE_TRY_AGAIN_LATER = 1013


class InferencePolicy(Protocol):
    def infer(self, obs: dict, embodiment: str | None = None, seed: int | None = None) -> Any:
        """`{"state", "images", "task"}` of that embodiment -> actions [H, J] (numpy or torch);
        `seed` fixes the sampling noise (passed only when a request or the server has one)."""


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
        seed: int | None = None,
        max_pending: int = DEFAULT_MAX_PENDING,
        max_connections: int = DEFAULT_MAX_CONNECTIONS,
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
        self.seed, self.max_pending, self.max_connections = seed, max_pending, max_connections
        self._infer_lock = threading.Lock()
        self._pending = threading.BoundedSemaphore(max_pending)
        self._count_lock = threading.Lock()
        self._connections = 0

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
            raise RequestError(
                f"'embodiment' {name!r:.80} is not served here; choose from {', '.join(self.embodiments)}"
            )
        return name

    def _seed_of(self, request: dict) -> int | None:
        seed = request.get("seed", self.seed)
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63
        ):
            raise RequestError(f"'seed' must be an integer in [0, 2**63), got {type(seed).__name__} {seed!r:.40}")
        return None if seed is None else int(seed)

    def infer(self, request: Any, client_waiting: Callable[[], bool] = lambda: True) -> dict | None:
        """One decoded request -> the reply map, or None when `client_waiting()` says, once the
        request's turn came, that nobody waits for it any more; `MorphformerError` for a bad request."""
        name = self._embodiment_of(request)
        served = self.embodiments[name]
        obs = request_to_observation(request, served.spec)
        seed = self._seed_of(request)
        with self._infer_lock:
            if not client_waiting():
                return None
            start = time.perf_counter()
            # `seed` only when there is one: a policy of the older two-argument form still serves
            actions = self.policy.infer(obs, embodiment=name, **({} if seed is None else {"seed": seed}))
            infer_ms = (time.perf_counter() - start) * 1e3
        actions = np.asarray(actions.detach().cpu() if hasattr(actions, "detach") else actions, dtype=np.float32)
        if actions.shape != served.action_shape or not np.isfinite(actions).all():
            raise RuntimeError(
                f"policy returned actions of shape {actions.shape} (all finite: {np.isfinite(actions).all()}); "
                f"expected finite {served.action_shape}"
            )
        return {"actions": actions, "server_timing": {"infer_ms": infer_ms}}

    def _reply(
        self, message: bytes | str, prev_total_ms: float | None, client_waiting: Callable[[], bool] = lambda: True
    ) -> bytes | str | None:
        """The reply frame to one request frame (None: its client has gone, nothing to send)."""
        if not self._pending.acquire(blocking=False):
            return f"error: busy: {self.max_pending} requests are waiting for inference; retry shortly"
        try:
            if isinstance(message, str):
                raise RequestError("send observations as binary msgpack frames, not text")
            reply = self.infer(unpackb(message), client_waiting)
            if reply is None:
                return None
            if prev_total_ms is not None:
                reply["server_timing"]["prev_total_ms"] = prev_total_ms
            return packb(reply)
        except MorphformerError as err:
            return _shortened(f"error: {err}")
        except Exception as err:  # a bug or a policy failure: report it, keep serving
            log.exception("inference failed")
            return _shortened(f"error: internal server error ({type(err).__name__}: {err})")
        finally:
            self._pending.release()

    def _handle(self, connection: ServerConnection) -> None:
        peer = connection.remote_address
        with self._count_lock:
            admitted = self._connections < self.max_connections
            self._connections += admitted
        if not admitted:
            log.warning("client %s refused: %d connections open", peer, self.max_connections)
            connection.close(CLOSE_TRY_AGAIN_LATER, f"busy: {self.max_connections} connections open; retry later")
            return
        log.info("client %s connected", peer)
        prev_total_ms = None
        try:
            connection.send(packb(self.metadata))
            for message in connection:
                start = time.perf_counter()
                reply = self._reply(message, prev_total_ms, lambda: connection.state is State.OPEN)
                if reply is None:
                    break
                connection.send(reply)
                prev_total_ms = (time.perf_counter() - start) * 1e3
        except ConnectionClosed:
            pass
        finally:
            with self._count_lock:
                self._connections -= 1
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


def _shortened(text: str) -> str:
    """An error reply of at most MAX_ERROR_CHARS characters (it may quote the request)."""
    if len(text) <= MAX_ERROR_CHARS:
        return text
    return f"{text[: MAX_ERROR_CHARS - 40]}... ({len(text):,} characters, cut)"


def _health_check(connection: ServerConnection, request: Request) -> Response | None:
    if request.path == "/healthz":
        return connection.respond(http.HTTPStatus.OK, "OK\n")
    return None


def policy_server_for(
    checkpoint: str,
    device: str | None = None,
    embodiment: str | None = None,
    max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
    seed: int | None = None,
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
        stats = policy.transform.norm_stats[name]
        spec = ObservationSpec(stats.state.dim, cameras, policy.env_state_dim(name))
        served[name] = ServedEmbodiment(spec, (policy.model.config.horizon, emb.num_joints), tuple(emb.joint_names))
    return PolicyServer(policy, served, {"checkpoint_step": policy.step}, max_message_bytes, seed)
