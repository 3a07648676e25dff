"""evaluate_policy on the real MuJoCo env, with a stand-in policy object (the infer_batch interface)."""

import gymnasium
import numpy as np
import pytest

from morphformer.errors import ConfigError
from morphformer.evaluate.rollout import LIFT_HEIGHT, RolloutConfig, evaluate_policy, run_trials
from morphformer.sim import make_env, make_expert

CONDITION = ("panda", "cube_in_bowl")


class HoldStill:
    """Stand-in policy: plans H copies of the current joint state; records what it was asked."""

    horizon = 16

    def __init__(self):
        self.batches = []

    def infer_batch(self, observations):
        self.batches.append(
            [(obs["task"], np.array(obs["state"]), obs["images"]["scene"].copy()) for obs in observations]
        )
        return np.stack([np.repeat(np.asarray(obs["state"])[None], self.horizon, 0) for obs in observations])


def hold_still_loader(embodiment: str) -> HoldStill:  # picklable: module level
    assert embodiment == "panda"
    return HoldStill()


def first_scenes(policy: HoldStill) -> list[np.ndarray]:
    return [scene for _, _, scene in policy.batches[0]]


def test_trials_on_the_sim_env_are_seeded_and_batched(tmp_path):
    config = RolloutConfig(trials=3, base_seed=10, replan_steps=8, num_envs=3, max_steps=16, image_size=32)
    policy = HoldStill()
    results = evaluate_policy(policy, [CONDITION], config)
    result = results[CONDITION]
    assert [t.seed for t in result.trials] == [10, 11, 12]
    assert all(t.steps == 16 and not t.success for t in result.trials)
    # one batched call for the three envs per replanning step: 16 steps / 8 = 2 calls
    assert [len(batch) for batch in policy.batches] == [3, 3]
    assert policy.batches[0][0][0] == "put the cube in the bowl"
    scenes = first_scenes(policy)
    assert not np.array_equal(scenes[0], scenes[1])  # the seed changes the initial scene

    again = HoldStill()
    evaluate_policy(again, [CONDITION], RolloutConfig(trials=1, base_seed=11, max_steps=8, image_size=32))
    np.testing.assert_array_equal(first_scenes(again)[0], scenes[1])  # same seed, same scene

    csv_path, json_path = result.save(tmp_path)
    assert (
        csv_path.read_text().splitlines()[0]
        == "seed,success,time_to_success,steps,max_lift,min_target_distance,start_target_distance"
    )
    assert len(csv_path.read_text().splitlines()) == 4 and json_path.is_file()


def test_workers_split_the_seeds_and_give_the_same_results():
    config = RolloutConfig(trials=4, replan_steps=4, num_envs=2, max_steps=8, image_size=32)
    single = evaluate_policy(hold_still_loader, [CONDITION], config)
    split = evaluate_policy(hold_still_loader, [CONDITION], RolloutConfig(**{**config.__dict__, "workers": 2}))
    assert split[CONDITION].trials == single[CONDITION].trials


def test_a_policy_object_cannot_be_sent_to_workers():
    with pytest.raises(ConfigError, match="picklable policy loader"):
        evaluate_policy(HoldStill(), [CONDITION], RolloutConfig(trials=2, workers=2))


class WithExpertAction(gymnasium.Wrapper):
    """Adds the scripted expert's next action to each observation (for a stand-in policy)."""

    def reset(self, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.expert = make_expert(self.env, seed)
        return self._with_action(obs), info

    def step(self, action):
        obs, *rest = self.env.step(action)
        return (self._with_action(obs), *rest)

    def _with_action(self, obs):
        return {**obs, "expert_action": np.asarray(self.expert.act(obs), dtype=np.float32)}


class ReplayExpert:
    def infer_batch(self, observations):
        return np.stack([np.repeat(obs["expert_action"][None], 16, 0) for obs in observations])


def test_successes_and_time_to_success_are_counted_on_the_sim_env():
    # the expert's absolute joint targets, stepped as they are (the Panda's default mode takes velocities), at 10 Hz
    make = lambda: WithExpertAction(make_env(*CONDITION, image_size=32, action_mode="absolute", control_hz=10))  # noqa: E731
    results = run_trials(ReplayExpert(), make, seeds=[0, 1], replan_steps=1, num_envs=2)
    assert any(r.success for r in results)
    for r in results:
        if r.success:  # the env ends the episode at success, well before the 150-step limit
            assert r.steps < 150 and 0 < r.time_to_success <= r.steps / 10 + 1e-6
            assert (
                r.max_lift >= LIFT_HEIGHT and r.min_target_distance == 0.0 < r.start_target_distance
            )  # picked up, put in
        else:
            assert r.time_to_success is None


class NoisyHold(HoldStill):
    """Stand-in policy drawing noise from torch's global RNG, as flow-matching sampling does."""

    def infer_batch(self, observations):
        import torch

        chunks = super().infer_batch(observations) + 1e-3 * torch.randn(len(observations), self.horizon, 8).numpy()
        self.chunks = getattr(self, "chunks", []) + [chunks]
        return chunks


def test_sampling_noise_is_seeded_by_the_trials_not_by_what_ran_before():
    import torch

    config = RolloutConfig(trials=2, num_envs=2, max_steps=8, image_size=32)
    first, second = NoisyHold(), NoisyHold()
    torch.manual_seed(1)
    evaluate_policy(first, [CONDITION], config)
    torch.manual_seed(2)
    evaluate_policy(second, [CONDITION], config)
    np.testing.assert_array_equal(first.chunks[0], second.chunks[0])
