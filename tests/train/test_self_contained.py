"""Self-describing checkpoints and run configs (docs/design/config.md): a checkpoint loads from its
folder alone, after the preset it came from changed and its robot description file is gone, and a
run's config.yaml reruns the run."""

import json
import shutil

import numpy as np
import pytest
import torch
import yaml
from train_helpers import TASK

from morphformer.cli import main
from morphformer.embodiment import BUILTIN_EMBODIMENTS
from morphformer.model import configuration as model_configuration
from morphformer.policy import load_policy
from morphformer.train import presets as train_presets
from morphformer.train.checkpoint import list_checkpoints, saved_config
from morphformer.train.config import CONFIG_FILE
from morphformer.train.presets import load_config

PRESET = "sim_tiny/kt_mix_film"


@pytest.fixture(scope="module")
def run(tmp_path_factory, datasets):
    """2 steps of sim_tiny/kt_mix_film with G = 2 (no preset's morphology) on a panda read from a copied URDF."""
    root = tmp_path_factory.mktemp("self_contained")
    robot = root / "my_panda.urdf"
    shutil.copy(BUILTIN_EMBODIMENTS["panda"], robot)
    config = root / "c.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "preset": PRESET,
                "steps": 2,
                "save_interval": 2,
                "warmup_steps": 0,
                "num_workers": 0,
                "batch_size": 2,
                "log_interval": 1,
                "datasets": [{"repo_id": "local/p", "embodiment": str(robot), "root": str(datasets["panda"])}],
            }
        )
    )
    argv = [
        "train",
        "--config",
        str(config),
        "--model.morphology.chunks=2",
        "--output",
        str(root / "run"),
        "--no-progress",
    ]
    assert main(argv) == 0
    return root


def _actions(policy) -> np.ndarray:
    obs = {
        "state": np.linspace(-0.5, 0.5, 8).astype(np.float32),
        "task": TASK,
        "images": {c: np.full((16, 16, 3), 100, np.uint8) for c in ("scene", "wrist")},
    }
    return policy.infer_batch([obs], noise=torch.randn(1, 16, 32, generator=torch.Generator().manual_seed(0)))


def test_checkpoint_holds_the_complete_config(run):
    step = list_checkpoints(run / "run")[-1]
    train = json.loads((step / "config.json").read_text())["train"]
    assert train["model"]["morphology"]["chunks"] == 2 and train["model"]["vision"]["image_size"] == 32
    assert saved_config(step) == load_config(
        run / "c.yaml", ["--model.morphology.chunks=2", f"--output_dir={run / 'run'}"]
    )


def test_checkpoint_loads_after_its_preset_changed_and_its_description_is_deleted(run, tmp_path, monkeypatch):
    step = list_checkpoints(run / "run")[-1]
    before = _actions(load_policy(step))
    tiny = model_configuration.PRESETS["tiny"]
    bigger = tiny.replace(vision=tiny.vision.__class__(64, 8, 128, 4, 256, 4), horizon=32)
    monkeypatch.setitem(model_configuration.PRESETS, "tiny", bigger)
    monkeypatch.setitem(model_configuration.MORPHOLOGY_VARIANTS, "kt_mix_film", model_configuration.MorphologyConfig())
    preset = train_presets.PRESETS[PRESET]
    monkeypatch.setitem(train_presets.PRESETS, PRESET, preset.replace(model=bigger, image_slots=("scene",)))
    robot = run / "my_panda.urdf"
    kept = tmp_path / "kept.urdf"
    shutil.move(robot, kept)
    try:
        policy = load_policy(step)
        assert policy.model.config.morphology.chunks == 2 and policy.model.config.vision.image_size == 32
        np.testing.assert_array_equal(_actions(policy), before)  # the same model, weights and robot
    finally:
        shutil.move(kept, robot)


def test_the_runs_config_file_reruns_it(run, tmp_path):
    """`morphformer train --config <run>/config.yaml` trains the same config (here into another folder)."""
    written = run / "run" / CONFIG_FILE
    assert written.read_text().startswith("# morphformer TrainConfig, complete")
    config = load_config(written)
    assert (
        config == saved_config(list_checkpoints(run / "run")[-1]) == load_config(run / "run")
    )  # a run folder means its config.yaml
    assert main(["train", "--config", str(written), "--output", str(tmp_path / "again"), "--no-progress"]) == 0
    assert load_config(tmp_path / "again" / CONFIG_FILE) == config.replace(output_dir=str(tmp_path / "again"))
    losses = [
        [json.loads(line)["loss"] for line in (folder / "metrics.jsonl").read_text().splitlines()]
        for folder in (run / "run", tmp_path / "again")
    ]
    assert losses[1] == pytest.approx(losses[0], rel=1e-5)


def test_a_checkpoint_folder_is_a_config_too(run):
    step = list_checkpoints(run / "run")[-1]
    assert load_config(step, ["--steps=5"]) == saved_config(step).replace(steps=5)
