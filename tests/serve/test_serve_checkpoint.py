"""`morphformer serve` on a real tiny checkpoint, driven by the openpi client."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from openpi_client.websocket_client_policy import WebsocketClientPolicy

from morphformer.serve.server import policy_server_for

TASK = "put the cube in the bowl"


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    from morphformer.testing.checkpoints import random_checkpoint

    return random_checkpoint(tmp_path_factory.mktemp("serve_ckpt"), tasks=(TASK,), frames=12)


def request(seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "observation/image": rng.integers(0, 256, (48, 64, 3), dtype=np.uint8),  # base camera ("scene")
        "observation/wrist_image": rng.integers(0, 256, (48, 64, 3), dtype=np.uint8),
        "observation/state": rng.normal(size=8).astype(np.float32),
        "prompt": TASK,
    }


def test_served_chunk_equals_in_process_inference(checkpoint):
    server = policy_server_for(str(checkpoint), device="cpu")
    (served_panda,) = server.embodiments.values()
    assert served_panda.spec.cameras == ("scene", "wrist") and served_panda.action_shape == (16, 8)
    with server.running() as address:
        client = WebsocketClientPolicy(*address)
        assert client.get_server_metadata()["embodiment"] == "panda"
        torch.manual_seed(7)
        served = client.infer(request())["actions"]
        client._ws.close()
    obs = request()
    torch.manual_seed(7)
    local = server.policy.infer(
        {
            "state": obs["observation/state"],
            "task": TASK,
            "images": {"scene": obs["observation/image"], "wrist": obs["observation/wrist_image"]},
        }
    )
    assert served.shape == (16, 8)
    np.testing.assert_allclose(served, local, rtol=1e-5, atol=1e-6)


def test_serve_command_answers_openpi_client(checkpoint):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    argv = [
        sys.executable,
        "-m",
        "morphformer.cli",
        "serve",
        "--checkpoint",
        str(checkpoint.parent.parent),
        "--port",
        "0",
        "--device",
        "cpu",
    ]
    process = subprocess.Popen(argv, env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    try:
        line = process.stdout.readline()  # "serving <dir> on ws://127.0.0.1:<port> (...)"
        assert "ws://127.0.0.1:" in line, line
        port = int(line.split("ws://127.0.0.1:")[1].split()[0])
        client = WebsocketClientPolicy("127.0.0.1", port)
        assert client.infer(request())["actions"].shape == (16, 8)
        with pytest.raises(RuntimeError, match="this policy's state has 8"):
            client.infer({**request(), "observation/state": np.zeros(3, np.float32)})
        client._ws.close()
    finally:
        process.terminate()
        process.wait(timeout=30)


def test_serve_command_with_missing_checkpoint_exits_2(tmp_path):
    from morphformer.cli import main

    assert main(["serve", "--checkpoint", str(tmp_path / "nothing")]) == 2


def test_droid_client_keys_drive_a_droid_preset_checkpoint(tmp_path):
    """The DROID runtime's request (exterior_image_1_left, wrist_image_left, joint_position +
    gripper_position, prompt) on a checkpoint trained through the `droid` dataset preset."""
    from morphformer.data.presets import DATASET_PRESETS, PI05_SLOTS, paper_dataset
    from morphformer.testing.checkpoints import smoke_config
    from morphformer.testing.random_dataset import write_random_dataset
    from morphformer.train.trainer import train

    preset = DATASET_PRESETS["droid"]
    data = write_random_dataset(
        tmp_path / "droid",
        list(preset.state_names),
        episodes=2,
        frames=8,
        image_size=16,
        cameras=tuple(preset.cameras),
        tasks=(TASK,),
        fps=preset.fps,
        action_splits=preset.action_splits,
    )
    config = smoke_config(
        tmp_path / "run", (paper_dataset("droid", root=str(data), episode_fraction=1.0),), image_slots=PI05_SLOTS
    )
    server = policy_server_for(str(train(config, show_progress=False)), device="cpu")
    assert server.embodiments["panda"].spec.cameras == ("exterior_1_left", "wrist_left")
    rng = np.random.default_rng(0)
    droid_request = {
        "observation/exterior_image_1_left": rng.integers(0, 256, (224, 224, 3), dtype=np.uint8),
        "observation/wrist_image_left": rng.integers(0, 256, (224, 224, 3), dtype=np.uint8),
        "observation/joint_position": rng.normal(size=7),
        "observation/gripper_position": np.array([0.3]),
        "prompt": TASK,
    }
    with server.running() as address:
        client = WebsocketClientPolicy(*address)
        assert client.get_server_metadata()["joints"][-1] == "panda_finger_joint1"
        reply = client.infer(droid_request)
        client._ws.close()
    assert reply["actions"].shape == (16, 8) and np.isfinite(reply["actions"]).all()


def test_a_checkpoint_of_two_robots_is_served_by_one_server(tmp_path):
    from morphformer.model.configuration import get_config
    from morphformer.testing.checkpoints import random_checkpoint

    checkpoint = random_checkpoint(tmp_path, ("panda", "so101"), tasks=(TASK,), model=get_config("tiny"))
    server = policy_server_for(str(checkpoint), device="cpu")
    assert set(server.embodiments) == {"panda", "so101"}
    so101 = {**request(), "observation/state": np.zeros(6, np.float32), "embodiment": "so101"}
    with server.running() as address:
        client = WebsocketClientPolicy(*address)
        assert client.infer({**request(), "embodiment": "panda"})["actions"].shape == (16, 8)
        torch.manual_seed(3)
        served = client.infer(so101)["actions"]
        client._ws.close()
    torch.manual_seed(3)
    local = server.policy.infer(
        {
            "state": so101["observation/state"],
            "task": TASK,
            "images": {"scene": so101["observation/image"], "wrist": so101["observation/wrist_image"]},
        },
        embodiment="so101",
    )
    assert served.shape == (16, 6)
    np.testing.assert_allclose(served, local, rtol=1e-5, atol=1e-6)
    only = policy_server_for(str(tmp_path / "run"), device="cpu", embodiment="so101")  # --embodiment: one robot
    assert list(only.embodiments) == ["so101"] and only.metadata["embodiment"] == "so101"


def test_a_seed_makes_the_served_actions_reproducible(checkpoint):
    """`serve --seed 0`: the same request gives the same actions twice; a request's own seed
    overrides the server's; without any seed the noise is fresh."""
    with policy_server_for(str(checkpoint), device="cpu", seed=0).running() as address:
        client = WebsocketClientPolicy(*address)
        first, second = (client.infer(request())["actions"] for _ in range(2))
        other = client.infer({**request(), "seed": 5})["actions"]
        again = client.infer({**request(), "seed": 5})["actions"]
        client._ws.close()
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(other, again)
    assert not np.array_equal(first, other)
    with policy_server_for(str(checkpoint), device="cpu").running() as address:
        client = WebsocketClientPolicy(*address)
        fresh = [client.infer(request())["actions"] for _ in range(2)]
        client._ws.close()
    assert not np.array_equal(*fresh)
