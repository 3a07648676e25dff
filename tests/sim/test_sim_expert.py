"""Scripted experts: >= 8/10 seeded successes per built-in task (the README reports 100 seeds),
grasping by contact only (the object is a free body throughout, no weld constraints)."""

import mujoco
import numpy as np
import pytest

from morphformer.errors import SimError
from morphformer.sim import TASKS, make_env, make_expert
from morphformer.sim.expert import measure_expert, run_expert_episode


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
    velocity = make_env("panda", "cube_in_bowl", obs_mode="state")
    assert velocity.action_mode == "velocity"
    (q_abs, ok_abs), (q_vel, ok_vel) = _joint_trajectory(absolute, 0), _joint_trajectory(velocity, 0)
    assert ok_abs and ok_vel and q_abs.shape == q_vel.shape
    np.testing.assert_allclose(q_vel, q_abs, atol=1e-6, rtol=0)
