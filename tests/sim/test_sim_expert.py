"""Scripted experts: >= 8/10 seeded successes per built-in task (docs/results.md reports 200 seeds),
grasping by contact only (the object is a free body throughout, no weld constraints)."""

import mujoco
import numpy as np
import pytest

from morphformer.errors import SimError
from morphformer.sim import TASKS, make_env, make_expert
from morphformer.sim.expert import grasp_yaw, measure_expert, run_expert_episode


@pytest.mark.parametrize(("embodiment", "task"), sorted(TASKS))
def test_expert_succeeds_on_at_least_8_of_10_seeds(embodiment, task):
    result = measure_expert(embodiment, task, range(1000, 1010))
    assert result["successes"] >= 8, result


def test_expert_grasps_by_contact_only():
    env = make_env("panda", "cube_in_bowl", obs_mode="state")
    info = run_expert_episode(env, seed=3)
    assert info["success"]
    model = env.model
    assert model.neq == sum(model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT for e in range(model.neq))  # mimics only
    assert model.body_jntnum[model.body("object").id] == 1  # still its own free joint
    assert model.jnt_type[model.body_jntadr[model.body("object").id]] == mujoco.mjtJoint.mjJNT_FREE


def test_expert_actions_respect_the_joint_limits_and_vary_with_the_seed():
    env = make_env("panda", "cube_in_bowl", obs_mode="state")
    traces = []
    for seed in (0, 0, 1):
        obs, _ = env.reset(seed=5)  # same scene, different expert noise seeds
        expert = make_expert(env, seed)
        actions = [expert.act(obs)]  # absolute targets, whatever the env's action mode
        for _ in range(20):
            obs, *_ = env.step(env.command_to_action(actions[-1]))
            actions.append(expert.act(obs))
        traces.append(np.stack(actions))
        assert np.all(traces[-1] >= env.lower - 1e-6) and np.all(traces[-1] <= env.upper + 1e-6)
    np.testing.assert_array_equal(traces[0], traces[1])
    assert not np.allclose(traces[0], traces[2])


def test_make_expert_rejects_other_envs():
    with pytest.raises(SimError, match="PickPlace env"):
        make_expert(object(), seed=0)


def _joint_trajectory(env, seed: int) -> tuple[np.ndarray, bool]:
    """[T, nq] qpos after each step of the expert's episode, driven through `expert.action`."""
    obs, _ = env.reset(seed=seed)
    expert, trace = make_expert(env, seed), []
    while True:
        obs, _, terminated, truncated, info = env.step(expert.action(obs))
        trace.append(env.data.qpos.copy())
        if terminated or truncated:
            return np.stack(trace), info["success"]


def test_velocity_mode_reproduces_the_absolute_expert_trajectory():
    absolute = make_env("panda", "cube_in_bowl", obs_mode="state", action_mode="absolute", control_hz=15)
    velocity = make_env("panda", "cube_in_bowl", obs_mode="state", action_mode="velocity")
    (q_abs, ok_abs), (q_vel, ok_vel) = _joint_trajectory(absolute, 0), _joint_trajectory(velocity, 0)
    assert ok_abs and ok_vel and q_abs.shape == q_vel.shape
    np.testing.assert_allclose(q_vel, q_abs, atol=1e-6, rtol=0)


def test_grasp_yaw_is_the_symmetric_grasp_nearest_the_reference():
    from morphformer.sim.tasks import BALL, BANANA, CUBE

    assert grasp_yaw(BALL, 0.3, 0.0) is None
    for yaw in np.linspace(-0.78, 0.78, 9):  # cube within +-45 deg: its own faces, turned to the reference
        assert grasp_yaw(CUBE, yaw, -np.pi / 2) == pytest.approx(yaw - np.pi / 2)
        assert grasp_yaw(CUBE, yaw + np.pi / 2, -np.pi / 2) == pytest.approx(yaw - np.pi / 2)  # the same cube
        assert grasp_yaw(BANANA, yaw - np.pi / 2, -np.pi / 2) == pytest.approx(yaw - np.pi / 2)
        assert grasp_yaw(BANANA, yaw + np.pi / 2, -np.pi / 2) == pytest.approx(yaw - np.pi / 2)


def _planned_grasp(env, yaw: float) -> tuple[float, np.ndarray]:
    """(closing yaw, [7] arm joints of the planned grasp pose) for the seed-0 scene, object turned to `yaw`."""
    obs, _ = env.reset(seed=0)
    adr = env.model.jnt_qposadr[env.model.body_jntadr[env.model.body("object").id]]
    env.data.qpos[adr + 3 : adr + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    mujoco.mj_forward(env.model, env.data)
    expert = make_expert(env, 0)
    expert.act(obs)  # plans the episode
    return float(np.arctan2(expert.closing[1], expert.closing[0])), expert.ik_seeds[0]


@pytest.mark.parametrize("task", ["cube_in_bowl", "banana_in_bin"])
def test_nearby_object_yaws_get_nearby_planned_grasps(task):
    env = make_env("panda", task, obs_mode="state")
    lo, hi = env.task.obj_yaw
    yaws = np.linspace(lo + 0.02, hi - 0.02, 12)
    plans = [_planned_grasp(env, yaw) for yaw in yaws]
    closing = np.array([c for c, _ in plans])
    joints = np.stack([q for _, q in plans])
    step = yaws[1] - yaws[0]
    np.testing.assert_allclose(np.diff(closing), step, atol=1e-6)  # the grasp turns with the object
    assert np.abs(np.diff(joints, axis=0)).max() < 2 * step  # and so does the arm, no branch jumps
