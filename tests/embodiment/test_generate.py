"""Generated arms: deterministic URDFs that load as embodiments (`morphformer embodiment generate`)."""

import json

import numpy as np
import pytest

from morphformer.cli import main
from morphformer.embodiment import load_embodiment
from morphformer.embodiment.generate import FAMILIES, HELD_OUT_ARMS, TRAINING_ARMS, generate_arm


def test_the_same_seed_writes_the_same_bytes_and_other_seeds_other_arms(tmp_path, capsys):
    for out in ("a", "b"):
        assert main(["embodiment", "generate", "--seed", "7", "--out", str(tmp_path / out)]) == 0
    first, second = ((tmp_path / out / "robot.urdf").read_bytes() for out in ("a", "b"))
    assert first == second and first.decode() == generate_arm(7).urdf
    assert "generated_s7_d" in capsys.readouterr().out
    assert len({generate_arm(seed).urdf for seed in range(8)}) == 8


def test_a_given_dof_is_the_drawn_arm_when_it_matches_and_otherwise_has_that_many_joints():
    arm = generate_arm(3)
    assert generate_arm(3, arm.dof).urdf == arm.urdf
    for dof in FAMILIES:
        embodiment = load_embodiment(_write(generate_arm(3, dof)))
        assert embodiment.num_joints == dof + 1  # the arm's revolute joints and the gripper's finger
        assert [j.type for j in embodiment.joints] == ["revolute"] * dof + ["prismatic"]
        assert embodiment.name == f"generated_s3_d{dof}"


def _write(arm, folder=None):
    import tempfile
    from pathlib import Path

    path = Path(folder or tempfile.mkdtemp()) / "robot.urdf"
    path.write_text(arm.urdf)
    return path


def test_embodiment_show_reads_a_generated_arm(tmp_path, capsys):
    path = _write(generate_arm(11), tmp_path)
    assert main(["embodiment", "show", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["joints"][-1] == "gripper_finger_joint" and len(summary["adjacency"]) == generate_arm(11).dof + 1


@pytest.mark.parametrize("argv", [["--seed", "-1"], ["--seed", "1", "--dof", "3"], ["--seed", "1", "--dof", "8"]])
def test_bad_seeds_and_dofs_are_one_line_errors(tmp_path, argv, capsys):
    assert main(["embodiment", "generate", *argv, "--out", str(tmp_path / "arm")]) == 2
    assert not (tmp_path / "arm").exists()


def test_the_training_and_held_out_arms_are_disjoint_and_large_enough():
    assert len(set(TRAINING_ARMS)) == len(TRAINING_ARMS) >= 16 and len(set(HELD_OUT_ARMS)) == len(HELD_OUT_ARMS) >= 8
    assert not set(TRAINING_ARMS) & set(HELD_OUT_ARMS)


def test_a_generated_arm_loads_by_name_from_a_cache_file_written_once(tmp_path, monkeypatch):
    from morphformer.embodiment.loader import cache_dir

    monkeypatch.setenv("MORPHFORMER_CACHE", str(tmp_path / "cache"))
    arm = generate_arm(TRAINING_ARMS[0])
    embodiment = load_embodiment(arm.name)
    assert embodiment.name == arm.name and embodiment.source == cache_dir() / "arms" / arm.name / "robot.urdf"
    assert embodiment.source.read_text() == arm.urdf
    assert _same_robot(embodiment, load_embodiment(_write(arm)))  # the robot of its written URDF
    written = embodiment.source.stat().st_mtime_ns
    embodiment.source.write_text(arm.urdf)  # a file holding the arm is kept
    kept = embodiment.source.stat().st_mtime_ns
    assert load_embodiment(arm.name).source.stat().st_mtime_ns == kept >= written
    embodiment.source.write_text("<robot/>")  # a damaged one is rewritten
    assert _same_robot(load_embodiment(arm.name), embodiment) and embodiment.source.read_text() == arm.urdf
    monkeypatch.delenv("MORPHFORMER_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "morphformer"


def _same_robot(a, b) -> bool:
    return (
        a.name == b.name
        and a.joints == b.joints
        and np.array_equal(a.descriptors, b.descriptors)
        and np.array_equal(a.spd, b.spd)
    )


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("generated_s1_d7", "seed 1 draws a 5-DoF arm, named generated_s1_d5"),
        ("generated_s1", "a generated arm is named generated_s<seed>_d<dof>"),
        ("generated_sx_d5", "a generated arm is named generated_s<seed>_d<dof>"),
        ("generated_s1_d5_x", "a generated arm is named generated_s<seed>_d<dof>"),
    ],
)
def test_a_malformed_generated_name_or_one_whose_dof_is_not_the_seeds_is_one_clear_error(
    tmp_path, monkeypatch, name, message, capsys
):
    monkeypatch.setenv("MORPHFORMER_CACHE", str(tmp_path))
    assert main(["embodiment", "show", name]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "arms").exists()
