"""`morphformer serve`: bad flags fail before the model loads; malformed requests get request errors."""

import socket

import numpy as np
import pytest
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
