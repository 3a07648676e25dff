"""`morphformer serve`: bad flags fail before the model loads; malformed requests get request errors."""

import socket
import threading
import time

import numpy as np
import pytest
from openpi_client.websocket_client_policy import WebsocketClientPolicy
from robust_helpers import assert_bad_input, run_cli

from morphformer.serve import server as server_module
from morphformer.serve.observation import ObservationSpec
from morphformer.serve.server import PolicyServer, ServedEmbodiment
from morphformer.serve.wire import packb


@pytest.fixture
def checkpoint_dir(tmp_path):
    """Looks like a step folder to `resolve_checkpoint`; loading it would fail (nothing may load it)."""
    (tmp_path / "config.json").write_text("{}")
    return tmp_path


@pytest.fixture
def no_model_load(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("the model was loaded before the flags were checked")

    monkeypatch.setattr(server_module, "policy_server_for", forbidden)


def serve(capsys, checkpoint, *flags):
    return run_cli(capsys, "serve", "--checkpoint", checkpoint, "--device", "cpu", *flags)


def test_port_in_use_fails_before_the_model_loads(capsys, checkpoint_dir, no_model_load):
    with socket.create_server(("127.0.0.1", 0)) as busy:
        port = busy.getsockname()[1]
        assert_bad_input(
            serve(capsys, checkpoint_dir, "--port", str(port)),
            f"cannot listen on 127.0.0.1:{port}",
            "Address already in use",
            "pick another --port",
        )


@pytest.mark.parametrize("port", ["-1", "65536", "99999"])
def test_port_out_of_range_fails_before_the_model_loads(port, capsys, checkpoint_dir, no_model_load):
    assert_bad_input(serve(capsys, checkpoint_dir, "--port", port), f"--port {port}: give a TCP port in 0..65535")


@pytest.mark.parametrize("size", ["0", "-1", "nan"])
def test_non_positive_message_limit_is_refused(size, capsys, checkpoint_dir, no_model_load):
    assert_bad_input(
        serve(capsys, checkpoint_dir, "--max-message-mb", size), f"--max-message-mb {size}: give a size > 0 in MiB"
    )


def test_unknown_host_fails_before_the_model_loads(capsys, checkpoint_dir, no_model_load):
    assert_bad_input(
        serve(capsys, checkpoint_dir, "--host", "no-such-host.invalid", "--port", "0"),
        "cannot listen on no-such-host.invalid:0",
    )


def test_missing_checkpoint_fails_before_the_port_is_taken(capsys, tmp_path, no_model_load):
    assert_bad_input(serve(capsys, tmp_path / "nope", "--port", "0"), "no checkpoint")


class EchoPolicy:
    def infer(self, obs, embodiment=None):
        return np.zeros((4, 2), np.float32)


def reply(server: PolicyServer, request: dict) -> str:
    answer = server._reply(packb(request), None)
    assert isinstance(answer, str), "expected an error reply"
    return answer


@pytest.fixture
def two_robots():
    served = ServedEmbodiment(ObservationSpec(state_dim=2, cameras=("scene",)), (4, 2))
    return PolicyServer(EchoPolicy(), {"a": served, "b": served})


def good_request(**changes):
    return {
        "observation/image": np.zeros((8, 8, 3), np.uint8),
        "observation/state": np.zeros(2, np.float32),
        "prompt": "pick",
        "embodiment": "a",
        **changes,
    }


@pytest.mark.parametrize("shape", [(0, 0, 3), (0, 8, 3), (3, 8, 0)])
def test_empty_image_is_a_request_error(shape, two_robots):
    answer = reply(two_robots, good_request(**{"observation/image": np.zeros(shape, np.uint8)}))
    assert answer.startswith("error: 'observation/image' is an empty image") and "internal" not in answer


@pytest.mark.parametrize("name", [[1, 2], {"x": 1}, 3])
def test_embodiment_that_is_not_a_string_is_a_request_error(name, two_robots):
    answer = reply(two_robots, good_request(embodiment=name))
    assert answer.startswith("error: 'embodiment' must be a string, one of a, b") and "internal" not in answer


def test_good_request_still_answers(two_robots):
    assert isinstance(two_robots._reply(packb(good_request()), None), bytes)


# ---- fairness: vanished clients, a bounded queue, capped connections, health during inference ----


class SlowPolicy:
    """Each inference takes `seconds`; counts the inferences run and signals when one starts."""

    def __init__(self, seconds: float) -> None:
        self.seconds, self.runs, self.started = seconds, 0, threading.Event()

    def infer(self, obs, embodiment=None):
        self.runs += 1
        self.started.set()
        time.sleep(self.seconds)
        return np.zeros((16, 8), np.float32)


SLOW_SPEC = {"panda": ServedEmbodiment(ObservationSpec(state_dim=8, cameras=()), (16, 8))}
STATE_REQUEST = {"observation/state": np.zeros(8, np.float32), "prompt": "pick up the cube"}


def test_clients_that_send_and_vanish_do_not_delay_the_next_reply():
    """20 clients send a request and disconnect at once: their inferences are skipped, so the next
    client waits at most for the one already running (before: it waited for all 20)."""
    from websockets.sync.client import connect

    policy = SlowPolicy(0.5)
    server = PolicyServer(policy, SLOW_SPEC, max_pending=32)
    with server.running() as (host, port):
        for _ in range(20):
            with connect(f"ws://{host}:{port}", compression=None) as ws:
                ws.recv()  # metadata
                ws.send(packb(STATE_REQUEST))
        client = WebsocketClientPolicy(host, port)
        start = time.perf_counter()
        assert client.infer(STATE_REQUEST)["actions"].shape == (16, 8)
        waited = time.perf_counter() - start
        client._ws.close()
    assert waited < 3 * policy.seconds + 1.0, waited  # 20 abandoned inferences would be 10 s
    assert policy.runs <= 3, policy.runs  # the real one and at most what started before a close arrived


def test_work_beyond_the_pending_bound_gets_an_immediate_busy_reply():
    policy = SlowPolicy(1.5)
    with PolicyServer(policy, SLOW_SPEC, max_pending=1).running() as address:
        first, second = WebsocketClientPolicy(*address), WebsocketClientPolicy(*address)
        worker = threading.Thread(target=first.infer, args=(STATE_REQUEST,))
        worker.start()
        assert policy.started.wait(10)
        start = time.perf_counter()
        with pytest.raises(RuntimeError, match="error: busy: 1 requests are waiting for inference; retry shortly"):
            second.infer(STATE_REQUEST)
        assert time.perf_counter() - start < policy.seconds  # not queued behind the running one
        worker.join(10)
        assert second.infer(STATE_REQUEST)["actions"].shape == (16, 8)  # served once there is room
        first._ws.close(), second._ws.close()


def test_connections_beyond_the_cap_are_closed_at_once():
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    with PolicyServer(SlowPolicy(0.0), SLOW_SPEC, max_connections=2).running() as (host, port):
        open_ones = [WebsocketClientPolicy(host, port) for _ in range(2)]
        with connect(f"ws://{host}:{port}") as extra, pytest.raises(ConnectionClosed) as closed:
            extra.recv(timeout=5)
        assert closed.value.rcvd.code == 1013 and "busy: 2 connections open" in closed.value.rcvd.reason
        open_ones.pop()._ws.close()
        time.sleep(0.2)  # the server notices the close
        late = WebsocketClientPolicy(host, port)  # room again
        assert late.infer(STATE_REQUEST)["actions"].shape == (16, 8)
        for client in (*open_ones, late):
            client._ws.close()


def test_the_health_check_answers_at_once_during_a_long_inference():
    import urllib.request

    policy = SlowPolicy(5.0)
    with PolicyServer(policy, SLOW_SPEC).running() as (host, port):
        client = WebsocketClientPolicy(host, port)
        worker = threading.Thread(target=client.infer, args=(STATE_REQUEST,))
        worker.start()
        assert policy.started.wait(10)
        start = time.perf_counter()
        with urllib.request.urlopen(f"http://{host}:{port}/healthz", timeout=5) as response:
            assert response.status == 200
        assert time.perf_counter() - start < 1.0
        worker.join(10)
        client._ws.close()


def test_an_error_reply_does_not_echo_a_huge_field():
    two = {**SLOW_SPEC, "so101": ServedEmbodiment(ObservationSpec(state_dim=6, cameras=()), (16, 6))}
    server = PolicyServer(SlowPolicy(0.0), two)
    reply = server._reply(packb({**STATE_REQUEST, "embodiment": "x" * 2**20}), None)
    assert reply.startswith("error: 'embodiment' 'xxx") and "is not served here" in reply
    assert len(reply) <= server_module.MAX_ERROR_CHARS
    long = server_module._shortened("error: " + "y" * 10_000)
    assert len(long) <= server_module.MAX_ERROR_CHARS and long.endswith("(10,007 characters, cut)")


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_a_bad_request_seed_is_a_request_error(seed):
    with PolicyServer(SlowPolicy(0.0), SLOW_SPEC).running() as address:
        client = WebsocketClientPolicy(*address)
        with pytest.raises(RuntimeError, match=r"'seed' must be an integer in \[0, 2\*\*63\)"):
            client.infer({**STATE_REQUEST, "seed": seed})
        client._ws.close()


def test_the_environment_state_key_named_in_the_error_is_the_one_read():
    """(was: the error said "send 'environment_state'", a key the server then ignored)"""
    from morphformer.errors import RequestError
    from morphformer.serve.observation import request_to_observation

    spec = ObservationSpec(state_dim=8, cameras=(), env_state_dim=14)
    with pytest.raises(RequestError, match=r"send 'observation/environment_state' \(14 floats\)"):
        request_to_observation(STATE_REQUEST, spec)
    with pytest.raises(RequestError, match="'observation/environment_state' has 3 values; this policy's has 14"):
        request_to_observation({**STATE_REQUEST, "observation/environment_state": [0.0] * 3}, spec)
    sent = {**STATE_REQUEST, "observation/environment_state": np.arange(14, dtype=np.float32)}
    np.testing.assert_array_equal(request_to_observation(sent, spec)["environment_state"], np.arange(14))
