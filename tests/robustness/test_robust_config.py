"""`morphformer train` config values: every bad one is one line naming the field, exit 2, nothing written."""

import pytest
from robust_helpers import assert_bad_input, run_cli, snapshot

from morphformer.errors import ConfigError
from morphformer.train.config import TrainConfig
from morphformer.train.presets import load_config

CASES = [
    # (override, text the error line must contain)
    ("--lr=nan", "lr must be a number > 0 and <= 1, got nan"),
    ("--lr=inf", "lr must be a number > 0 and <= 1, got inf"),
    ("--lr=-1e-4", "lr must be a number > 0"),
    ("--lr=1e39", "lr must be a number > 0 and <= 1, got 1e+39"),
    ("--min_lr=1", "min_lr (1.0) must be <= lr"),
    ("--num_workers=-1", "num_workers must be >= 0, got -1"),
    ("--grad_clip=-1", "grad_clip must be a number > 0 (inf: no clipping), got -1.0"),
    ("--grad_clip=nan", "grad_clip must be a number > 0"),
    ("--batch_size=true", "batch_size: Couldn't parse 'true' into an int"),
    ("--steps=0", "steps must be >= 1, got 0"),
    ("--steps=1.5", "steps: Couldn't parse '1.5' into an int"),
    ("--seed=-1", "seed must be >= 0"),
    ("--keep_checkpoints=-2", "keep_checkpoints must be >= 0"),
    ("--weight_decay=-0.1", "weight_decay must be a number >= 0"),
    ("--ema_decay=1", "ema_decay must be a number in (0, 1) or null"),
    ("--image_slots=5", "image_slots: expected a list, got '5'"),
    ("--image_slots=[scene, scene]", "image_slots must be a list of distinct camera slot names"),
    ("--image_slots=[scene,scene]", "distinct camera slot names"),
    ("--betas=5", "betas: expected a list, got '5'"),
    ("--betas=[0.9,1.5]", "betas[1] must be a number in [0, 1), got 1.5"),
    ("--betas=[0.9]", "betas: Expected 2 items, got 1"),
    ("--datasets=5", "datasets: expected a list, got '5'"),
    ("--datasets.0.weight=nan", "datasets[0].weight must be a number > 0, got nan"),
    ("--datasets.0.episode_fraction=2", "datasets[0].episode_fraction must be a number in (0, 1]"),
    ("--datasets.0.action_joints=a", "datasets.0.action_joints: expected a list, got 'a'"),
    ("--fsdp=1", "fsdp: Couldn't parse '1' into a bool"),
    ("--finetune=lora", "finetune: Cannot convert 'lora' into one of: apft, full"),
    ("--model.horizon=abc", "model.horizon: Couldn't parse 'abc' into an int"),
    ("--model.horizon=0", "model: horizon must be an integer >= 1, got 0"),
    ("--model.vision=1", "model.vision: expected a mapping (SiglipConfig fields), got '1'"),
    ("--model.no_such=1", "model: The fields `no_such` are not valid for Pi05Config"),
    (
        "--model.morphology.topology=ring",
        "model.morphology.topology: Cannot convert 'ring' into one of: none, full, mix",
    ),
    ("--model.morphology.chunks=3", "model.morphology: chunks must be one of 1, 2, 4, 8, 16, got 3"),
    ("--model.morphology.aux_tokens=-1", "model.morphology: aux_tokens must be an integer >= 0, got -1"),
    ("--model.time_max_period=nan", "model: time_max_period must be a finite number > 0, got nan"),
    ("--model.expert.depth=0", "model.expert: depth must be an integer >= 1, got 0"),
    ("--lr.x=1", "lr is a value (0.001), not a mapping or list"),
    ("--image_slots.7=x", "image_slots has no entry '7'"),
    ("--stepz=3", "The fields `stepz` are not valid for TrainConfig"),
    ("steps", "expected --key=value"),
    ("--model_overrides.horizon=32", "model_overrides is the old config format"),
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
    config = load_config(
        "sim_tiny", ["--name=2024", "--output_dir=1e3", "--datasets.0.root=007", "--datasets.1.root=null"]
    )
    assert (config.name, config.output_dir, config.datasets[0].root, config.datasets[1].root) == (
        "2024",
        "1e3",
        "007",
        None,
    )


def test_a_bad_value_in_a_nested_file_mapping_names_its_path(capsys, workdir):
    path = workdir / "c.yaml"
    path.write_text("preset: sim_tiny\nmodel:\n  morphology: {chunks: 3}\n")
    assert_bad_input(
        run_cli(capsys, "train", "--config", path),
        f"{path}: model.morphology: chunks must be one of 1, 2, 4, 8, 16, got 3",
    )


def test_direct_construction_is_checked_too():
    with pytest.raises(ConfigError, match="grad_clip"):
        TrainConfig(grad_clip=-1.0)
    with pytest.raises(ConfigError, match="batch_size must be an integer"):
        TrainConfig(batch_size=True)
    assert TrainConfig(grad_clip=float("inf")).grad_clip == float("inf")  # no clipping


def test_python_lists_are_accepted_as_tuples():
    config = TrainConfig(image_slots=["scene"], betas=[0.9, 0.99])
    assert config.image_slots == ("scene",) and config.betas == (0.9, 0.99)


def test_a_bool_in_a_file_is_no_number(capsys, workdir):
    path = workdir / "c.yaml"
    path.write_text("preset: sim_tiny\nbatch_size: true\n")  # draccus alone would read it as 1
    assert_bad_input(run_cli(capsys, "train", "--config", path), f"{path}: batch_size: expected a number, got true")
