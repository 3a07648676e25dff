"""The policy server, driven by the real openpi client (openpi-client from PyPI)."""

from __future__ import annotations

import time
import tracemalloc
import urllib.request

import numpy as np
import pytest
from openpi_client import msgpack_numpy
from openpi_client.websocket_client_policy import WebsocketClientPolicy
from websockets.exceptions import ConnectionClosedError

from morphformer.serve.observation import ObservationSpec
from morphformer.serve.server import PolicyServer, ServedEmbodiment

HORIZON, JOINTS = 16, 8
SPEC = ObservationSpec(state_dim=JOINTS, cameras=("exterior_1_left", "wrist_left"))
PANDA = {"panda": ServedEmbodiment(SPEC, (HORIZON, JOINTS))}


class StateEchoPolicy:
    """Test double of `RobotPolicy.infer`: the chunk repeats the state, scaled per step, and
    records what it was given, so tests see exactly how requests were mapped."""

    def __init__(self) -> None:
        self.last_obs: dict | None = None

    def infer(self, obs: dict, embodiment: str | None = None) -> np.ndarray:
        self.last_obs, self.last_embodiment = obs, embodiment
        return obs["state"][None, :] * np.arange(1, HORIZON + 1, dtype=np.float32)[:, None]


def droid_request(seed: int = 0, image_size: int = 224) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "observation/exterior_image_1_left": rng.integers(0, 256, (image_size, image_size, 3), dtype=np.uint8),
        "observation/wrist_image_left": rng.integers(0, 256, (image_size, image_size, 3), dtype=np.uint8),
        "observation/joint_position": rng.normal(size=7),
        "observation/gripper_position": rng.uniform(size=1),
        "prompt": "put the marker in the cup",
    }


@pytest.fixture
def policy() -> StateEchoPolicy:
    return StateEchoPolicy()


@pytest.fixture
def served(policy):
    server = PolicyServer(policy, PANDA, max_message_bytes=2**20)
    with server.running() as address:
        yield address


@pytest.fixture
def client(served) -> WebsocketClientPolicy:
    client = WebsocketClientPolicy(*served)
    yield client
    client._ws.close()


def test_metadata_is_sent_on_connect(client):
    meta = client.get_server_metadata()
    assert meta["embodiment"] == "panda"
    assert (meta["action_horizon"], meta["action_dim"], meta["state_dim"]) == (HORIZON, JOINTS, JOINTS)
    assert meta["cameras"] == list(SPEC.cameras)


def test_droid_request_maps_to_state_images_and_task(client, policy):
    request = droid_request()
    reply = client.infer(request)
    state = np.concatenate([request["observation/joint_position"], request["observation/gripper_position"]])
    assert reply["actions"].shape == (HORIZON, JOINTS) and reply["actions"].dtype == np.float32
    np.testing.assert_allclose(reply["actions"][2], 3 * state, rtol=1e-6)
    np.testing.assert_array_equal(
        policy.last_obs["images"]["exterior_1_left"], request["observation/exterior_image_1_left"]
    )
    np.testing.assert_array_equal(policy.last_obs["images"]["wrist_left"], request["observation/wrist_image_left"])
    assert policy.last_obs["task"] == request["prompt"]
    assert reply["server_timing"]["infer_ms"] >= 0


def test_generic_keys_and_chw_float_images_are_accepted(client, policy):
    image = np.random.default_rng(1).uniform(size=(3, 32, 48)).astype(np.float32)
    request = {
        "observation/state": np.linspace(-1, 1, JOINTS).astype(np.float32),
        "observation/images/exterior_1_left": image,
        "observation/wrist_left": np.zeros((32, 48, 3), np.uint8),
        "prompt": "stack the cups",
    }
    client.infer(request)
    seen = policy.last_obs["images"]["exterior_1_left"]
    assert seen.shape == (32, 48, 3) and seen.dtype == np.uint8
    np.testing.assert_array_equal(seen, (np.moveaxis(image, 0, -1) * 255).round().astype(np.uint8))


def test_second_reply_reports_previous_round_trip(client):
    client.infer(droid_request())
    assert client.infer(droid_request())["server_timing"]["prev_total_ms"] > 0


def _without(request: dict, key: str) -> dict:
    return {k: v for k, v in request.items() if k != key}


MALFORMED_REQUESTS = {
    "no prompt": _without(droid_request(), "prompt"),
    "no wrist image": _without(droid_request(), "observation/wrist_image_left"),
    "no state": _without(droid_request(), "observation/joint_position"),
    "prompt not a string": {**droid_request(), "prompt": 3},
    "state too short": {**droid_request(), "observation/joint_position": np.zeros(6)},
    "state of strings": {**droid_request(), "observation/joint_position": ["a"] * 7},
    "state with nan": {**droid_request(), "observation/joint_position": np.full(7, np.nan)},
    "image 2-D": {**droid_request(), "observation/wrist_image_left": np.zeros((224, 224), np.uint8)},
    "image 4 channels": {**droid_request(), "observation/wrist_image_left": np.zeros((64, 64, 4), np.uint8)},
    "image int64": {**droid_request(), "observation/wrist_image_left": np.zeros((64, 64, 3), np.int64)},
    "image float out of range": {**droid_request(), "observation/wrist_image_left": np.full((64, 64, 3), 7.0)},
    "not a map": [1, 2, 3],
}


@pytest.mark.parametrize("name", MALFORMED_REQUESTS)
def test_malformed_request_gets_error_reply_and_connection_keeps_serving(client, name):
    with pytest.raises(RuntimeError, match="error: "):
        client.infer(MALFORMED_REQUESTS[name])
    assert client.infer(droid_request())["actions"].shape == (HORIZON, JOINTS)


RAW_FRAMES = {
    "garbage bytes": b"\xc1\x00\xff\x13garbage",
    "truncated msgpack": msgpack_numpy.packb(droid_request(image_size=8))[:-5],
    "array bytes do not match shape": msgpack_numpy.packb(
        {b"__ndarray__": True, b"data": b"\x00" * 10, b"dtype": "<f4", b"shape": (7,)}
    ),
    "object dtype": msgpack_numpy.packb({b"__ndarray__": True, b"data": b"\x00" * 8, b"dtype": "|O", b"shape": (1,)}),
    "text frame": "hello",
}


@pytest.mark.parametrize("name", RAW_FRAMES)
def test_undecodable_frame_gets_error_reply_and_connection_keeps_serving(client, name):
    client._ws.send(RAW_FRAMES[name])
    reply = client._ws.recv()
    assert isinstance(reply, str) and reply.startswith("error: ")
    assert client.infer(droid_request())["actions"].shape == (HORIZON, JOINTS)


def test_oversized_payload_is_refused_and_server_keeps_serving(served, client):
    with pytest.raises(ConnectionClosedError) as closed:
        client.infer(droid_request(image_size=600))  # 2 x 1.08 MB > 1 MiB limit
    assert closed.value.rcvd.code == 1009  # "message too big"
    fresh = WebsocketClientPolicy(*served)
    assert fresh.infer(droid_request())["actions"].shape == (HORIZON, JOINTS)
    fresh._ws.close()


def test_policy_failure_gets_error_reply_and_server_keeps_serving():
    class FailsOnce:
        calls = 0

        def infer(self, obs, embodiment=None):
            self.calls += 1
            if self.calls == 1:
                raise ValueError("boom")
            return np.zeros((HORIZON, JOINTS))

    with PolicyServer(FailsOnce(), PANDA).running() as address:
        client = WebsocketClientPolicy(*address)
        with pytest.raises(RuntimeError, match=r"internal server error .*boom"):
            client.infer(droid_request())
        assert client.infer(droid_request())["actions"].shape == (HORIZON, JOINTS)
        client._ws.close()


def test_health_check_answers_without_handshake(served):
    host, port = served
    with urllib.request.urlopen(f"http://{host}:{port}/healthz", timeout=5) as response:
        assert response.status == 200


def test_binds_loopback_by_default(served):
    assert served[0] == "127.0.0.1"


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_thousand_sequential_requests_do_not_grow_memory(client):
    request = droid_request(image_size=64)
    for _ in range(100):  # warm-up: allocator pools, websocket buffers
        client.infer(request)
    tracemalloc.start()
    rss_before, traced_before = _rss_bytes(), tracemalloc.get_traced_memory()[0]
    start = time.perf_counter()
    for _ in range(1000):
        assert client.infer(request)["actions"].shape == (HORIZON, JOINTS)
    elapsed = time.perf_counter() - start
    traced_growth = tracemalloc.get_traced_memory()[0] - traced_before
    tracemalloc.stop()
    rss_growth = _rss_bytes() - rss_before
    assert traced_growth < 256 * 2**10, f"Python heap grew {traced_growth} bytes over 1,000 requests"
    assert rss_growth < 16 * 2**20, f"RSS grew {rss_growth} bytes over 1,000 requests"
    assert elapsed < 60


def test_one_server_drives_several_embodiments_named_by_each_request():
    so101 = ServedEmbodiment(ObservationSpec(state_dim=6, cameras=("front",)), (HORIZON, 6))
    policy = StateEchoPolicy()
    with PolicyServer(policy, {**PANDA, "so101": so101}).running() as address:
        client = WebsocketClientPolicy(*address)
        meta = client.get_server_metadata()
        assert set(meta["embodiments"]) == {"panda", "so101"} and meta["embodiments"]["so101"]["state_dim"] == 6
        assert client.infer({**droid_request(), "embodiment": "panda"})["actions"].shape == (HORIZON, JOINTS)
        assert policy.last_embodiment == "panda"
        so101_request = {
            "observation/state": np.ones(6, np.float32),
            "observation/images/front": droid_request()["observation/wrist_image_left"],
            "prompt": "pick the orange",
            "embodiment": "so101",
        }
        assert client.infer(so101_request)["actions"].shape == (HORIZON, 6) and policy.last_embodiment == "so101"
        with pytest.raises(RuntimeError, match="add 'embodiment'"):
            client.infer(droid_request())  # unnamed: which robot?
        with pytest.raises(RuntimeError, match="'ur5e' is not served here"):
            client.infer({**droid_request(), "embodiment": "ur5e"})
        assert client.infer({**droid_request(), "embodiment": "panda"})["actions"].shape == (
            HORIZON,
            JOINTS,
        )  # still serving
        client._ws.close()


def test_a_state_track_request_carries_its_environment_state():
    from morphformer.errors import RequestError
    from morphformer.serve.observation import request_to_observation

    request = {**droid_request(), "observation/environment_state": [0.5] * 14}
    observation = request_to_observation(request, SPEC)
    assert observation["environment_state"].dtype == np.float32 and observation["environment_state"].shape == (14,)
    assert "environment_state" not in request_to_observation(droid_request(), SPEC)
    with pytest.raises(RequestError, match="environment_state' contains NaN"):
        request_to_observation({**droid_request(), "observation/environment_state": [float("nan")] * 14}, SPEC)
