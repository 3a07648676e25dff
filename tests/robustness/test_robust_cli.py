"""Flags: a malformed flag or a negative --seed is one line and exit 2 for every command."""

import pytest
from robust_helpers import assert_bad_input, run_cli, snapshot

from morphformer.errors import ConfigError
from morphformer.evaluate.rollout import RolloutConfig


def test_eval_negative_seed(capsys, workdir):
    (workdir / "ckpt").mkdir()
    assert_bad_input(
        run_cli(capsys, "eval", "--checkpoint", workdir / "ckpt", "--task", "cube_in_bowl", "--seed", "-1"),
        "--seed -1",
        "must be >= 0",
    )
    assert snapshot(workdir) == {"ckpt": (-1, 0)}  # no eval/ folder


def test_sim_show_negative_seed(capsys, workdir):
    result = run_cli(
        capsys,
        "sim",
        "show",
        "--embodiment",
        "panda",
        "--task",
        "cube_in_bowl",
        "--seed",
        "-1",
        "--out",
        workdir / "f.png",
    )
    assert_bad_input(result, "--seed -1", "must be >= 0")
    assert snapshot(workdir) == {}


def test_collect_negative_seed(capsys, workdir):
    result = run_cli(
        capsys,
        "collect",
        "--embodiment",
        "panda",
        "--task",
        "cube_in_bowl",
        "--episodes",
        "1",
        "--seed",
        "-1",
        "--out",
        workdir / "d",
    )
    assert_bad_input(result, "--seed -1", "must be >= 0")
    assert snapshot(workdir) == {}


def test_sim_expert_negative_seed(capsys, workdir):
    assert_bad_input(
        run_cli(capsys, "sim", "expert", "--embodiment", "panda", "--task", "cube_in_bowl", "--seed", "-3"), "--seed -3"
    )


def test_malformed_flag_value_is_one_line(capsys, workdir):
    line = assert_bad_input(
        run_cli(capsys, "eval", "--checkpoint", "x", "--task", "t", "--trials", "many"), "--trials", "invalid int value"
    )
    assert "usage:" not in line


def test_missing_required_flag_is_one_line(capsys, workdir):
    assert_bad_input(run_cli(capsys, "serve"), "--checkpoint", "required")


def test_unknown_subcommand_choice_is_one_line(capsys, workdir):
    assert_bad_input(run_cli(capsys, "sim", "juggle"), "invalid choice")


@pytest.mark.parametrize(
    "field, value, text",
    [
        ("base_seed", -1, "--seed must be >= 0"),
        ("max_steps", 0, "--max-steps must be >= 1"),
        ("videos", -1, "--videos must be >= 0"),
        ("image_size", 0, "--image-size must be >= 1"),
    ],
)
def test_rollout_config_ranges(field, value, text):
    with pytest.raises(ConfigError, match=text):
        RolloutConfig(**{field: value})


def test_help_still_exits_0(capsys):
    code, out, _ = run_cli(capsys, "eval", "--help")
    assert code == 0 and "--checkpoint" in out
