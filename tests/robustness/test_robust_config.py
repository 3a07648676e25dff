"""`morphformer train` config values: every bad one is one line naming the field, exit 2, nothing written."""

import pytest
from robust_helpers import assert_bad_input, run_cli, snapshot

from morphformer.errors import ConfigError
from morphformer.train.config import TrainConfig, load_config

CASES = [
    # (override, text the error line must contain)
    ("lr=nan", "lr must be a number > 0, got nan"),
    ("lr=inf", "lr must be a number > 0, got inf"),
    ("lr=-1e-4", "lr must be a number > 0"),
    ("min_lr=1", "min_lr (1.0) must be <= lr"),
    ("num_workers=-1", "num_workers must be >= 0, got -1"),
    ("grad_clip=-1", "grad_clip must be a number > 0 (inf: no clipping), got -1.0"),
    ("grad_clip=nan", "grad_clip must be a number > 0"),
    ("batch_size=true", "batch_size: expected a number, got true"),
    ("steps=0", "steps must be >= 1, got 0"),
    ("steps=1.5", "steps: expected an integer, got 1.5"),
    ("seed=-1", "seed must be >= 0"),
    ("keep_checkpoints=-2", "keep_checkpoints must be >= 0"),
    ("weight_decay=-0.1", "weight_decay must be a number >= 0"),
    ("ema_decay=1", "ema_decay must be a number in (0, 1) or null"),
    ("image_slots=5", "image_slots must be a list, e.g. [scene, wrist]; got 5"),
    ("image_slots=[scene, scene]", "image_slots must be a list of distinct camera slot names"),
    ("image_slots=[scene,scene]", "distinct camera slot names"),
    ("betas=5", "betas must be a list, e.g. [0.9, 0.95]; got 5"),
    ("betas=[0.9,1.5]", "betas[1] must be a number in [0, 1), got 1.5"),
    ("betas=[0.9]", "betas must be a list of two numbers"),
    ("datasets=5", "datasets must be a list of dataset mappings"),
    ("datasets.0.weight=nan", "datasets[0].weight must be a number > 0, got nan"),
    ("datasets.0.episode_fraction=2", "datasets[0].episode_fraction must be a number in (0, 1]"),
    ("datasets.0.action_joints=a", "datasets[0].action_joints must be a list of joint names"),
    ("fsdp=1", "fsdp must be a bool, got 1"),
    ("finetune=lora", "finetune must be 'apft' or 'full'"),
    ("model_overrides.horizon=abc", "model_overrides.horizon: expected an integer, got 'abc'"),
    ("model_overrides.horizon=0", "model_overrides.horizon must be >= 1, got 0"),
    ("model_overrides.vision=1", "model_overrides.vision: a nested config cannot be overridden"),
    ("model_overrides.no_such=1", "model_overrides.no_such: unknown field; known:"),
    ("morphology_overrides.topology=ring", "morphology_overrides.topology must be one of 'none'"),
    ("morphology_overrides.chunks=3", "chunks must be one of 1, 2, 4, 8, 16"),
    ("lr.x=1", "lr is a value (0.001), not a mapping or list"),
    ("image_slots.7=x", "image_slots has no entry '7'"),
]


@pytest.mark.parametrize("override, text", CASES, ids=[c[0] for c in CASES])
def test_bad_value_is_one_line_exit_2_and_nothing_written(override, text, capsys, workdir):
    assert_bad_input(run_cli(capsys, "train", "--config", "sim_tiny", override, "--no-progress"), text)
    assert snapshot(workdir) == {}  # no runs/ folder


def test_broken_yaml_file_is_one_line(capsys, workdir):
    path = workdir / "c.yaml"
    path.write_text("preset: sim_tiny\nsteps: [1, 2\nlr: 1\n")
    before = snapshot(workdir)
    assert_bad_input(run_cli(capsys, "train", "--config", path), f"{path}: not valid YAML", "line ", "fix the file")
    assert snapshot(workdir) == before


def test_yaml_that_is_not_a_mapping_is_one_line(capsys, workdir):
    path = workdir / "c.yaml"
    path.write_text("- just\n- a list\n")
    assert_bad_input(run_cli(capsys, "train", "--config", path), "expected a mapping of TrainConfig fields")


def test_bad_value_in_a_yaml_file_names_the_file(capsys, workdir):
    path = workdir / "c.yaml"
    path.write_text("preset: sim_tiny\ngrad_clip: -1\n")
    assert_bad_input(run_cli(capsys, "train", "--config", path), f"{path}: grad_clip must be a number > 0")


def test_text_fields_keep_the_text_as_written():
    config = load_config("sim_tiny", ["name=2024", "output_dir=1e3", "datasets.0.root=007"])
    assert (config.name, config.output_dir, config.datasets[0].root) == ("2024", "1e3", "007")


def test_direct_construction_is_checked_too():
    with pytest.raises(ConfigError, match="grad_clip"):
        TrainConfig(grad_clip=-1.0)
    with pytest.raises(ConfigError, match="batch_size must be an integer"):
        TrainConfig(batch_size=True)
    assert TrainConfig(grad_clip=float("inf")).grad_clip == float("inf")  # no clipping


def test_python_lists_are_accepted_as_tuples():
    config = TrainConfig(image_slots=["scene"], betas=[0.9, 0.99])
    assert config.image_slots == ("scene",) and config.betas == (0.9, 0.99)
