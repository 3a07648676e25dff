"""`morphformer pretrain-vision`: the tower it writes, where its training frames come from, its errors."""

import contextlib
import io
import json

import numpy as np
import pytest
import torch

from morphformer.cli import main
from morphformer.data.dataset import SIDECAR, DatasetSpec
from morphformer.errors import ConfigError
from morphformer.model import Pi05Policy
from morphformer.testing.random_dataset import write_random_dataset
from morphformer.train.presets import load_config
from morphformer.train.pretrain_vision import PretrainPlan, pretrain_vision, recorded_frames, save_tower, tasks_of
from morphformer.train.trainer import load_vision

JOINTS = [f"joint{i}" for i in range(6)]


def test_the_tower_it_trains_is_one_the_policy_loads(tmp_path):
    model = load_config("sim_tiny").model
    plan = PretrainPlan(tasks=(("panda", "cube_in_bowl"),), scenes=4, heldout=2, steps=3)
    tower, report = pretrain_vision(model.vision, plan, progress=False)
    assert set(report["heldout"]) == {"panda/cube_in_bowl"} and report["steps"] == 3
    assert all(np.isfinite(v) for v in report["heldout"]["panda/cube_in_bowl"].values())
    save_tower(tower, tmp_path / "tower.safetensors")
    assert [p.name for p in tmp_path.iterdir()] == ["tower.safetensors"]  # no temporary file left
    policy = Pi05Policy(model)
    load_vision(policy, str(tmp_path / "tower.safetensors"))
    assert all(torch.equal(v, tower.state_dict()[k]) for k, v in policy.vision.state_dict().items())


def test_recorded_frames_hold_out_the_last_episodes_and_read_the_xy(tmp_path):
    root = write_random_dataset(tmp_path / "ds", JOINTS, episodes=10, frames=4, env_state_dims=14)
    images, targets, held_out = recorded_frames(str(root), 32, stride=1)
    assert images.shape == (40, 2, 3, 32, 32) and images.min() >= -1 and images.max() <= 1
    assert held_out.tolist() == [False] * 36 + [True] * 4  # episode 9 of 0..9
    import pyarrow.parquet as pq

    env_state = np.stack(pq.read_table(root / "data").column("observation.environment_state").to_numpy(False))
    np.testing.assert_allclose(targets, env_state[:, [0, 1, 7, 8]])


def test_recorded_frames_need_an_environment_state(tmp_path):
    root = write_random_dataset(tmp_path / "ds", JOINTS, episodes=1, frames=2)
    with pytest.raises(ConfigError, match="environment_state; record it"):
        recorded_frames(str(root), 32, stride=1)


def test_tasks_come_from_the_datasets_collect_recorded(tmp_path):
    specs = []
    for i, (embodiment, task) in enumerate([("panda", "cube_in_bowl"), ("so101", "orange_on_plate")] * 2):
        (tmp_path / f"d{i}" / "meta").mkdir(parents=True)
        (tmp_path / f"d{i}" / SIDECAR).write_text(json.dumps({"embodiment": embodiment, "task": task}))
        specs.append(DatasetSpec(repo_id=f"local/d{i}", embodiment=embodiment, root=str(tmp_path / f"d{i}")))
    assert tasks_of(specs) == (("panda", "cube_in_bowl"), ("so101", "orange_on_plate"))
    with pytest.raises(ConfigError, match="--tasks"):
        tasks_of([DatasetSpec(repo_id="lerobot/droid", embodiment="panda")])


def test_the_command_writes_the_tower_and_refuses_bad_flags(tmp_path, capsys):
    out = tmp_path / "tower.safetensors"
    common = ["pretrain-vision", "--config", "sim_tiny", "--out", str(out), "--no-progress"]
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        status = main(
            [*common, "--tasks", "so101:orange_on_plate", "--scenes", "2", "--heldout", "1", "--steps", "1", "--json"]
        )
    assert status == 0 and out.is_file()
    assert set(json.loads(stdout.getvalue().splitlines()[-1])["heldout"]) == {"so101/orange_on_plate"}
    out.unlink()
    assert main([*common, "--tasks", "panda:juggling"]) == 2
    assert "not a built-in sim task" in capsys.readouterr().err
    assert main([*common, "--tasks", "panda:cube_in_bowl", "--scenes", "0"]) == 2
    assert "--scenes must be >= 1" in capsys.readouterr().err
    assert main(["pretrain-vision", "--config", "sim_tiny", "--tasks", "panda:cube_in_bowl"]) == 2
    assert "--out is required" in capsys.readouterr().err
    assert not out.exists()
