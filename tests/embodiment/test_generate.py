"""Generated arms: deterministic URDFs that load as embodiments (`morphformer embodiment generate`)."""

import json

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
