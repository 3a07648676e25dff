"""The gymnasium env: spaces, seeding, rendering, registration, errors."""

import gymnasium
import mujoco
import numpy as np
import pytest

from morphformer.errors import SimError
from morphformer.sim import ENV_ID, make_env


def test_observation_and_action_shapes(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="rgb", image_size=32)
    obs, info = env.reset(seed=0)
    assert obs["state"].shape == (toy_arm.num_joints,) and obs["state"].dtype == np.float32
    assert set(obs["images"]) == {"scene", "wrist"}
    assert all(img.shape == (32, 32, 3) and img.dtype == np.uint8 for img in obs["images"].values())
    assert obs["task"] == "put the cube in the bowl"
    assert env.action_space.shape == (toy_arm.num_joints,)
    assert env.observation_space.contains(obs)
    obs, _, _, _, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs) and {"success", "is_success", "time_to_success"} <= set(info)


def test_state_mode_skips_images_and_gives_object_poses(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state")
    obs, _ = env.reset(seed=0)
    assert "images" not in obs
    assert obs["object_poses"]["object"].shape == (7,) and obs["object_poses"]["target"].shape == (7,)


def test_rendered_images_are_not_constant(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="rgb", image_size=48)
    obs, _ = env.reset(seed=0)
    assert obs["images"]["scene"].std() > 5.0
    assert env.render().shape == (48, 48, 3)


def _rollout(env, seed: int, steps: int = 8) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    trace = [obs["object_poses"]["object"], obs["object_poses"]["target"]]
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(env.lower, env.upper))
        trace.append(obs["state"])
    return np.concatenate(trace)


def test_a_seed_determines_the_episode(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state")
    first, again, other = _rollout(env, 7), _rollout(env, 7), _rollout(env, 8)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first[:14], other[:14])


def test_seeds_randomise_layout_distractors_and_colours(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state")
    layouts = []
    for seed in range(12):
        env.reset(seed=seed)
        layouts.append(env.layout)
    assert len({layout.obj.xy for layout in layouts}) == 12
    assert len({tuple(p.kind.name for p in layout.distractors) for layout in layouts}) > 1
    assert len({layout.obj.rgba for layout in layouts}) == 12 and len({layout.obj.scale for layout in layouts}) == 12


def test_actions_are_clipped_to_the_joint_limits(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state")
    env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(np.full(toy_arm.num_joints, 10.0))
    assert np.all(obs["state"] <= env.upper + 0.05)


def test_time_limit_truncates(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state", control_hz=10)
    env.reset(seed=0)
    for step in range(env.max_episode_steps):  # noqa: B007 (read after the loop)
        _, _, terminated, truncated, _ = env.step(env.home_position())
    assert truncated and not terminated and step + 1 == 40


def test_gymnasium_make_builds_the_registered_env(toy_arm):
    env = gymnasium.make(ENV_ID, embodiment=toy_arm, task="cube_in_bowl", obs_mode="state")
    obs, _ = env.reset(seed=0)
    assert obs["state"].shape == (toy_arm.num_joints,)


def test_control_rate_is_exact(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state", control_hz=15)
    env.reset(seed=0)
    env.step(env.home_position())
    assert env.time == pytest.approx(1 / 15)


def test_wrong_size_or_non_finite_actions_are_sim_errors(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state")
    env.reset(seed=0)
    with pytest.raises(SimError, match="takes 4"):
        env.step(np.zeros(7))
    with pytest.raises(SimError, match="non-finite"):
        env.step(np.full(4, np.nan))


def test_unknown_task_is_a_sim_error(toy_arm):
    with pytest.raises(SimError, match="unknown embodiment/task"):
        make_env(toy_arm, "stack_the_cups")


@pytest.mark.parametrize(
    ("embodiment", "task", "num_joints"),
    [
        ("panda", "cube_in_bowl", 8),
        ("so101", "orange_on_plate", 6),
        ("g1_dex1", "red_block_in_yellow_box", 16),
    ],
)
def test_builtin_observation_and_action_shapes(embodiment, task, num_joints):
    env = make_env(embodiment, task, obs_mode="rgb", image_size=32)
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == (num_joints,) and obs["state"].shape == (num_joints,)
    np.testing.assert_allclose(obs["state"], env.home_position(), atol=0.031)  # home + seeded jitter
    for image in obs["images"].values():
        assert image.shape == (32, 32, 3) and image.std() > 1.0
    assert env.observation_space.contains(obs)


def test_action_mode_and_rate_default_to_the_rig(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state")
    assert (env.action_mode, env.control_hz) == ("absolute", 10.0)
    panda = make_env("panda", "cube_in_bowl", obs_mode="state")
    assert (panda.action_mode, panda.control_hz, panda.metadata["render_fps"]) == ("absolute", 15.0, 15.0)
    assert make_env("so101", "orange_on_plate", obs_mode="state").action_mode == "absolute"
    with pytest.raises(SimError, match="action_mode"):
        make_env(toy_arm, "cube_in_bowl", action_mode="torque")


def test_velocity_action_space_bounds_arm_speeds_and_gripper_positions(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state", action_mode="velocity")
    bound = 3.0 * env.rig.max_joint_speed
    np.testing.assert_allclose(env.action_space.low, [-bound] * 3 + [0.0])
    np.testing.assert_allclose(env.action_space.high, [bound] * 3 + [0.04])


def test_velocity_action_moves_the_target_from_the_measured_position(toy_arm):
    env = make_env(toy_arm, "cube_in_bowl", obs_mode="state", action_mode="velocity", control_hz=10)
    env.reset(seed=0)
    measured = env.data.qpos[env._qpos_adr].copy()
    env.step(np.array([1.0, -0.5, 0.0, 0.01]))
    np.testing.assert_allclose(env.data.ctrl, np.append(measured[:3] + [0.1, -0.05, 0.0], 0.01))  # gripper absolute
    target = np.array([0.2, 0.4, 1.0, 0.03])
    np.testing.assert_allclose(env.action_to_target(env.command_to_action(target)), target, atol=1e-12)


def test_environment_state_is_object_then_target_pose_with_w_non_negative(toy_arm):
    for mode in ("state", "rgb"):
        env = make_env(toy_arm, "cube_in_bowl", obs_mode=mode, image_size=16)
        obs, _ = env.reset(seed=3)
        state = obs["environment_state"]
        assert state.shape == (14,) and state.dtype == np.float32 and env.observation_space.contains(obs)
        for pose, body in ((state[:7], "object"), (state[7:], "target")):
            raw = env.body_pose(body)
            np.testing.assert_allclose(pose[:3], raw[:3])
            assert pose[3] >= 0 and np.allclose(np.abs(pose[3:]), np.abs(raw[3:]))
            np.testing.assert_allclose(np.linalg.norm(pose[3:]), 1.0, atol=1e-6)
    adr = env.model.jnt_qposadr[env.model.body_jntadr[env.model.body("object").id]]
    env.data.qpos[adr + 3 : adr + 7] *= -1.0  # the same rotation with w < 0
    mujoco.mj_forward(env.model, env.data)
    assert env.body_pose("object")[3] < 0
    np.testing.assert_allclose(env.environment_state(), state, atol=1e-6)
