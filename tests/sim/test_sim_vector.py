"""The in-process vector runner: batched observations, lock-step episodes without auto-reset."""

import numpy as np

from morphformer.sim.vector import VectorEnv


def test_vector_env_batches_observations_and_holds_finished_episodes(toy_arm):
    vec = VectorEnv.make(3, toy_arm, "cube_in_bowl", obs_mode="rgb", image_size=16)
    obs, infos = vec.reset(seeds=[0, 1, 2])
    assert obs["state"].shape == (3, toy_arm.num_joints) and obs["images"]["scene"].shape == (3, 16, 16, 3)
    assert obs["environment_state"].shape == (3, 14)
    assert obs["task"] == ["put the cube in the bowl"] * 3 and len(infos) == 3
    home = np.stack([env.home_position() for env in vec.envs])
    steps = 0
    while not vec.done.all():
        obs, _, terminated, truncated, infos = vec.step(home)
        steps += 1
    assert steps == vec.envs[0].max_episode_steps and truncated.all() and not terminated.any()
    times = [env.time for env in vec.envs]
    vec.step(home)  # finished envs are not stepped again
    assert [env.time for env in vec.envs] == times


def test_vector_env_seeds_match_single_envs(toy_arm):
    vec = VectorEnv.make(2, toy_arm, "cube_in_bowl", obs_mode="state")
    obs, _ = vec.reset(seeds=[4, 9])
    single = VectorEnv.make(1, toy_arm, "cube_in_bowl", obs_mode="state")
    obs_9, _ = single.reset(seeds=[9])
    np.testing.assert_array_equal(obs["object_poses"]["object"][1], obs_9["object_poses"]["object"][0])
