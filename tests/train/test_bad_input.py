"""Bad input stops with one clear line (exit 2) and loses nothing."""

import pytest
from train_helpers import TASK, write_config

from morphformer.cli import main
from morphformer.embodiment import load_embodiment
from morphformer.errors import CheckpointError
from morphformer.policy import load_policy
from morphformer.testing.random_dataset import write_random_dataset
from morphformer.train.checkpoint import list_checkpoints


def _train(capsys, *args):
    code = main(["train", *args, "--no-progress"])
    return code, capsys.readouterr().err.strip().splitlines()


def _error_line(lines):
    errors = [line for line in lines if line.startswith("error: ")]
    assert len(errors) == 1, lines
    return errors[0]


def test_dataset_whose_action_dim_differs_is_a_one_line_error(tmp_path, capsys):
    bad = write_random_dataset(
        tmp_path / "bad", load_embodiment("so101").joint_names, episodes=1, frames=4, action_dims=7
    )
    config = write_config(tmp_path / "c.yaml", {"so101": bad})
    code, lines = _train(capsys, "--config", str(config), "--output", str(tmp_path / "run"))
    assert code == 2
    line = _error_line(lines)
    assert (
        "DatasetMismatch" not in line
        and "'action' has 7 dims but embodiment 'so101' has 6" in line
        and str(bad) in line
    )


def test_missing_dataset_is_a_one_line_error(tmp_path, capsys):
    config = write_config(tmp_path / "c.yaml", {"panda": tmp_path / "no_such_dataset"})
    code, lines = _train(capsys, "--config", str(config), "--output", str(tmp_path / "run"))
    assert code == 2 and "no LeRobot dataset at" in _error_line(lines) and "no_such_dataset" in _error_line(lines)


def test_unknown_preset_and_override_are_one_line_errors(tmp_path, capsys):
    assert _train(capsys, "--config", "droid_apft/no_such_variant")[0] == 2
    config = write_config(tmp_path / "c.yaml", {})
    code, lines = _train(capsys, "--config", str(config), "no_such_field=3")
    assert code == 2 and "no_such_field" in _error_line(lines)


@pytest.fixture(scope="module")
def trained(tmp_path_factory, datasets):
    """A 4-step run with checkpoints at steps 2 and 4."""
    root = tmp_path_factory.mktemp("trained")
    config = write_config(root / "c.yaml", datasets, steps=4, save_interval=2, warmup_steps=1)
    assert main(["train", "--config", str(config), "--output", str(root / "run"), "--no-progress"]) == 0
    return config, root / "run"


def test_resuming_with_another_model_config_is_a_checkpoint_error(trained, capsys):
    config, run = trained
    code, lines = _train(
        capsys,
        "--config",
        str(config),
        "--output",
        str(run),
        "--resume",
        "--model.morphology.kinematic_tokens=true",
        "--steps=6",
    )
    line = _error_line(lines)
    assert (
        code == 2
        and "written by another config" in line
        and "model.morphology.kinematic_tokens: checkpoint False vs config True" in line
    )
    assert [p.name for p in list_checkpoints(run)] == ["step_00000002", "step_00000004"]


def test_resuming_with_another_tower_rate_is_a_checkpoint_error(trained, capsys):
    config, run = trained  # the saved optimiser state has one parameter group, vision_lr two
    code, lines = _train(
        capsys, "--config", str(config), "--output", str(run), "--resume", "--vision_lr=1e-4", "--steps=6"
    )
    line = _error_line(lines)
    assert code == 2 and "vision_lr: checkpoint None vs config 0.0001" in line
    assert [p.name for p in list_checkpoints(run)] == ["step_00000002", "step_00000004"]


def test_fresh_run_into_a_used_folder_is_refused(trained, capsys):
    config, run = trained
    code, lines = _train(capsys, "--config", str(config), "--output", str(run))
    assert code == 2 and "--resume" in _error_line(lines)


def test_corrupt_checkpoint_is_a_checkpoint_error(trained, tmp_path):
    import shutil

    _, run = trained
    broken = tmp_path / "broken"
    shutil.copytree(list_checkpoints(run)[-1], broken)
    data = (broken / "model.safetensors").read_bytes()
    (broken / "model.safetensors").write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="corrupt"):
        load_policy(broken)


def test_nan_actions_stop_a_resumed_run_before_anything_is_written(trained, datasets, tmp_path, capsys):
    """Resumed on panda data holding a NaN action: refused when the dataset opens (not at its first
    batch), the run folder untouched."""
    import shutil

    config, run = trained
    shutil.copytree(run, tmp_path / "run")
    joints = load_embodiment("panda").joint_names
    nan = write_random_dataset(
        tmp_path / "nan_panda", joints, episodes=1, frames=12, tasks=(TASK,), nan_action_at=(0, 11)
    )
    config = write_config(tmp_path / "c.yaml", {**datasets, "panda": nan}, steps=40, save_interval=2, warmup_steps=1)
    before = sorted((p, p.stat().st_mtime_ns) for p in (tmp_path / "run").rglob("*"))
    code, lines = _train(capsys, "--config", str(config), "--output", str(tmp_path / "run"), "--resume")
    line = _error_line(lines)
    assert code == 2
    assert f"dataset {nan}: non-finite 'action' values in 1 frame(s), the first is frame 11" in line
    assert sorted((p, p.stat().st_mtime_ns) for p in (tmp_path / "run").rglob("*")) == before


def test_non_finite_image_or_loss_names_the_sample():
    import dataclasses

    import torch

    from morphformer.data.transforms import PolicyBatch
    from morphformer.embodiment import EmbodimentBatch
    from morphformer.model import Observation
    from morphformer.train.trainer import batch_problem

    images = torch.zeros(3, 3, 8, 8)
    images[2, 0, 1, 1] = float("inf")
    obs = Observation(
        {"scene": images},
        {"scene": torch.ones(3, dtype=torch.bool)},
        torch.zeros(3, 4, dtype=torch.long),
        torch.ones(3, 4, dtype=torch.bool),
    )
    emb = EmbodimentBatch.from_embodiments([load_embodiment("so101")]).repeat(3)
    batch = PolicyBatch(obs, torch.zeros(3, 2, 32), torch.ones(3, 32, dtype=torch.bool), emb, ("d[0]", "d[1]", "d[2]"))
    assert batch_problem(batch, torch.zeros(3)) == "non-finite image scene values in sample d[2]"
    clean = dataclasses.replace(batch, obs=dataclasses.replace(obs, images={"scene": torch.zeros(3, 3, 8, 8)}))
    assert batch_problem(clean, torch.tensor([0.0, float("nan"), 0.0])) == "non-finite loss in sample d[1]"
    assert batch_problem(clean, torch.zeros(3)) is None


def test_resuming_from_a_corrupt_training_state_is_a_one_line_error(trained, tmp_path, capsys):
    import shutil

    config, run = trained
    shutil.copytree(run, tmp_path / "run")
    state = list_checkpoints(tmp_path / "run")[-1] / "training_state.safetensors"
    state.write_bytes(state.read_bytes()[:100])
    code, lines = _train(capsys, "--config", str(config), "--output", str(tmp_path / "run"), "--resume", "steps=6")
    assert code == 2 and "corrupt" in _error_line(lines) and "training state" in _error_line(lines)
