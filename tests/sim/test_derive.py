"""Rigs derived from the description alone (sim/derive.py): a generated arm is mounted, homed and
driven by the scripted expert; an arm whose links are too short is refused with the reason."""

from pathlib import Path

import numpy as np
import pytest

from morphformer.cli import main
from morphformer.embodiment import generate, load_embodiment
from morphformer.embodiment.generate import TRAINING_ARMS, ArmRanges, generate_arm
from morphformer.errors import SimError
from morphformer.sim import derive, make_env


def _arm_path(tmp_path: Path, seed: int) -> Path:
    path = tmp_path / f"s{seed}" / "robot.urdf"
    path.parent.mkdir()
    path.write_text(generate_arm(seed).urdf)
    return path


@pytest.fixture(scope="module")
def training_arm(tmp_path_factory) -> Path:
    """The first training arm's URDF, one file for the module (its derived rig is cached per file)."""
    return _arm_path(tmp_path_factory.mktemp("arms"), TRAINING_ARMS[0])


def test_the_derived_rig_holds_the_fingers_down_above_the_table(training_arm):
    embodiment = load_embodiment(training_arm)
    rig = derive.rig_for(embodiment)
    assert rig is derive.rig_for(embodiment)  # cached per description
    assert rig.arms[0].gripper == "gripper_finger_joint" and rig.arms[0].ee_link == "gripper_hand"
    np.testing.assert_allclose(rig.arms[0].approach, (0, 0, 1), atol=1e-6)  # the fingers point along the hand's z
    env = make_env(embodiment, "can_in_mug", obs_mode="state")
    env.reset(seed=0)
    tcp = env.data.site_xpos[env.model.site("tcp0").id]
    np.testing.assert_allclose(tcp, derive.HOME_TCP, atol=0.04)  # home +- the per-seed posture jitter
    assert env.data.xmat[env.model.body("gripper_hand").id].reshape(3, 3)[2, 2] < -0.95  # pointing down
    assert not derive.workspace_gaps(embodiment)
    assert derive.action_noise(embodiment.name) == rig.action_noise  # planning's value, without a derivation


def test_sim_expert_runs_on_a_generated_arm(training_arm, capsys):
    assert main(["sim", "expert", "--embodiment", str(training_arm), "--task", "can_in_mug", "--episodes", "2"]) == 0
    assert f"generated_s{TRAINING_ARMS[0]}_d" in capsys.readouterr().out


def test_an_arm_with_short_links_is_refused_for_its_workspace(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(generate, "RANGES", ArmRanges(upper=(0.15, 0.15), fore=(0.12, 0.12)))
    path = _arm_path(tmp_path, 0)
    assert main(["sim", "qualify", "--embodiment", str(path), "--episodes", "1"]) == 1
    out = capsys.readouterr().out
    assert "refused: its workspace does not cover the table" in out and "points out of reach" in out


def test_an_arm_whose_expert_falls_short_is_refused_with_its_success_count(training_arm, monkeypatch):
    monkeypatch.setattr(derive, "MIN_EXPERT_SUCCESS", 1.01)  # no arm can pass: the expert check must refuse
    verdict = derive.qualify(load_embodiment(training_arm), "can_in_mug", range(1))
    assert (
        not verdict["accepted"]
        and "its expert succeeds on" in verdict["reason"]
        and "sampled scenes" in verdict["reason"]
    )


def test_a_robot_without_a_parallel_gripper_gets_no_derived_rig():
    with pytest.raises(SimError, match="no parallel gripper"):
        derive.derive_rig(load_embodiment("so101"))


def test_generated_arms_have_generated_tasks_only(training_arm):
    with pytest.raises(SimError, match="generated arms have no task"):
        make_env(training_arm, "cube_in_bowl")


def test_a_generated_arm_is_simulated_by_its_name_alone(tmp_path, monkeypatch):
    from morphformer.sim.env import resolve_embodiment

    monkeypatch.setenv("MORPHFORMER_CACHE", str(tmp_path))
    name = generate_arm(TRAINING_ARMS[1]).name
    assert resolve_embodiment(name).source == tmp_path / "arms" / name / "robot.urdf"
    env = make_env(name, "can_in_mug", obs_mode="state")
    obs, _ = env.reset(seed=0)
    assert env.embodiment.name == name and obs["state"].shape == (env.embodiment.num_joints,)
