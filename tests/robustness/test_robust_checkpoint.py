"""Checkpoints: nothing in one can run code, pruning never leaves a half-deleted step folder, and a
checkpoint loads without the robot description it was trained from."""

import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from robust_helpers import TASK, assert_bad_input, copy_run, resume, run_cli, snapshot

from morphformer.embodiment import load_embodiment
from morphformer.errors import CheckpointError
from morphformer.policy import load_policy
from morphformer.train import checkpoint as ckpt
from morphformer.train.state_io import load_state, rng_state, save_state, set_rng_state

SRC = Path(__file__).resolve().parents[2] / "src" / "morphformer"


class Payload:
    """Unpickling this creates `marker`: the proof that a loader ran code from a file."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def plant(path: Path, marker: Path) -> None:
    path.write_bytes(pickle.dumps({"optimizer": Payload(marker)}))


def test_a_checkpoint_holds_no_pickle(run):
    step = ckpt.list_checkpoints(run / "run")[-1]
    names = sorted(p.name for p in step.iterdir())
    assert "training_state.safetensors" in names and "rng_state_0.safetensors" in names and "embodiments.json" in names
    assert not [n for n in names if n.endswith((".pt", ".pkl", ".pickle", ".bin"))]


@pytest.mark.parametrize("target", ["training_state.safetensors", "rng_state_0.safetensors"])
def test_planted_pickle_in_the_training_state_is_refused_and_never_runs(target, run, tmp_path, capsys):
    folder = copy_run(run, tmp_path)
    marker = tmp_path / "payload_ran"
    plant(ckpt.list_checkpoints(folder)[-1] / target, marker)
    before = snapshot(folder)
    assert_bad_input(
        resume(capsys, run, folder),
        target,
        "unreadable training state",
        "the checkpoint is corrupt, use an earlier one",
    )
    assert not marker.exists()  # the payload did not run
    assert snapshot(folder) == before  # nothing written or changed


def test_legacy_pickled_training_state_is_never_unpickled(run, tmp_path, capsys):
    """A format-1 checkpoint (training_state.pt, a pickle) is refused for --resume and for inference, unopened."""
    folder = copy_run(run, tmp_path)
    step = ckpt.list_checkpoints(folder)[-1]
    marker = tmp_path / "payload_ran"
    (step / "training_state.safetensors").unlink()
    plant(step / "training_state.pt", marker)
    plant(step / "rng_state_0.pt", marker)
    meta = json.loads((step / "config.json").read_text())
    (step / "config.json").write_text(json.dumps({**meta, "format": 1}))
    before = snapshot(folder)
    assert_bad_input(
        resume(capsys, run, folder),
        "checkpoint format 1 predates self-describing checkpoints",
        "training_state.pt is a pickle, which is never loaded",
        "retrain with this version",
    )
    with pytest.raises(CheckpointError, match="format 1 predates"):
        load_policy(step)
    assert not marker.exists() and snapshot(folder) == before


def test_format_2_checkpoint_is_refused_with_the_reason(run, tmp_path, capsys):
    """Format 2 named its model preset (and so broke when the preset changed); this version says so."""
    folder = copy_run(run, tmp_path)
    step = ckpt.list_checkpoints(folder)[-1]
    meta = json.loads((step / "config.json").read_text())
    (step / "config.json").write_text(json.dumps({**meta, "format": 2}))
    assert_bad_input(
        run_cli(capsys, "eval", "--checkpoint", step, "--task", "cube_in_bowl", "--trials", "1"),
        "format 2 predates self-describing checkpoints",
        "names a model preset",
    )


def test_no_module_unpickles():
    """No source file calls torch.load or pickle's loaders (what made planted payloads run)."""
    offenders = [
        str(p.relative_to(SRC))
        for p in SRC.rglob("*.py")
        if any(s in p.read_text() for s in ("torch.load(", "pickle.load", "pickle.Unpickler", "weights_only=False"))
    ]
    assert offenders == []


def test_state_round_trips_exactly(tmp_path):
    tree = {
        "state": {0: {"step": torch.tensor(3.0), "exp_avg": torch.randn(4, 2)}},
        "groups": [{"betas": (0.9, 0.95), "lr": 1 / 3}],
        "none": None,
        "flag": True,
        "__tensor__": "not a marker",
        "rng": torch.get_rng_state(),
    }
    save_state(tree, tmp_path / "s.safetensors")
    back = load_state(tmp_path / "s.safetensors")
    assert (
        back["groups"] == tree["groups"]
        and back["none"] is None
        and back["flag"] is True
        and back["__tensor__"] == "not a marker"
    )
    assert torch.equal(back["state"][0]["exp_avg"], tree["state"][0]["exp_avg"]) and torch.equal(
        back["rng"], tree["rng"]
    )
    assert back["state"][0]["step"].dtype == torch.float32 and list(back["state"]) == [0]


def test_rng_state_is_plain_and_restores_every_generator():
    import random

    state = rng_state()
    assert isinstance(state["numpy"][1], list) and isinstance(state["python"][1], list)
    expected = (torch.rand(2), np.random.rand(2), random.random())
    torch.rand(5), np.random.rand(5), random.random()
    set_rng_state(state)
    got = (torch.rand(2), np.random.rand(2), random.random())
    assert torch.equal(got[0], expected[0]) and np.array_equal(got[1], expected[1]) and got[2] == expected[2]


def test_a_kill_during_pruning_never_leaves_a_half_deleted_step_folder(tmp_path, monkeypatch):
    run = tmp_path / "run"
    for step in (1, 2, 3):
        folder = ckpt.step_dir(run, step)
        folder.mkdir(parents=True)
        for name in ("config.json", "model.safetensors", "training_state.safetensors"):
            (folder / name).write_text(name)
    real_rmtree = shutil.rmtree

    def killed(path, *args, **kwargs):  # deletes one file of the folder, then the process dies
        next(Path(path).iterdir()).unlink()
        raise KeyboardInterrupt

    monkeypatch.setattr(shutil, "rmtree", killed)
    with pytest.raises(KeyboardInterrupt):
        ckpt.prune_checkpoints(run, keep=2)
    monkeypatch.setattr(shutil, "rmtree", real_rmtree)
    steps = ckpt.list_checkpoints(run)
    assert [p.name for p in steps] == ["step_00000002", "step_00000003"]  # the half-deleted one is not a step folder
    assert all(len(list(p.iterdir())) == 3 for p in steps)
    assert [p.name for p in (run / "checkpoints").iterdir() if p.name.startswith(".pruned-")] == [
        ".pruned-step_00000001"
    ]
    assert ckpt.resolve_checkpoint(run).name == "step_00000003"
    ckpt.prune_checkpoints(run, keep=2)  # the next prune cleans the leftover
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["step_00000002", "step_00000003"]


def test_checkpoint_loads_after_its_robot_description_is_deleted(run, tmp_path):
    folder = copy_run(run, tmp_path)
    robot = run / "robots" / "my_panda.urdf"
    saved = ckpt.stored_embodiments(ckpt.list_checkpoints(folder)[-1])
    moved = tmp_path / "elsewhere.urdf"
    shutil.move(robot, moved)
    try:
        assert not robot.exists()
        policy = load_policy(folder)
        (emb,) = policy.embodiments.values()
        assert emb.joint_names == load_embodiment("panda").joint_names
        np.testing.assert_array_equal(emb.descriptors, load_embodiment(moved).descriptors)
        assert saved[str(robot)].source == robot  # the path it came from, for messages only
        obs = {
            "state": np.zeros(8, np.float32),
            "task": TASK,
            "images": {c: np.zeros((16, 16, 3), np.uint8) for c in ("scene", "wrist")},
        }
        assert policy.infer(obs).shape == (16, 8)
    finally:
        shutil.move(moved, robot)


def test_resuming_after_the_description_changed_is_refused(run, tmp_path, capsys):
    folder = copy_run(run, tmp_path)
    robot = run / "robots" / "my_panda.urdf"
    original = robot.read_text()
    robot.write_text(original.replace('<lateral_friction value="1.0"', '<lateral_friction value="0.5"', 1))
    try:
        assert robot.read_text() != original
        before = snapshot(folder)
        assert_bad_input(
            resume(capsys, run, folder), "is not the robot this checkpoint was trained with", "restore its description"
        )
        assert snapshot(folder) == before
    finally:
        robot.write_text(original)


def test_corrupt_embodiments_file_is_a_checkpoint_error(run, tmp_path):
    folder = copy_run(run, tmp_path)
    step = ckpt.list_checkpoints(folder)[-1]
    (step / "embodiments.json").write_text('{"x": {"version": 1, "joints": 3}}')
    with pytest.raises(CheckpointError, match="unreadable embodiments"):
        load_policy(step)
