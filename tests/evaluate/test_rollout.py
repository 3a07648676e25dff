"""Rollout loop: seeded trials, batched replanning, open-loop chunks, per-trial files."""

import csv
import json

import gymnasium
import numpy as np
import pytest

from morphformer.errors import ConfigError
from morphformer.evaluate.rollout import LIFT_HEIGHT, RolloutConfig, TaskResult, TrialResult, run_trials


class ReachEnv(gymnasium.Env):
    """Stand-in env: the seed places a goal; success when the absolute action hits it."""

    def __init__(self, limit: int = 20):
        self.limit, self.log = limit, []

    def reset(self, seed=None, options=None):
        self.goal = np.random.default_rng(seed).uniform(-1, 1, 2)
        self.t = 0
        self.log.append(("reset", seed))
        return self._obs(), {}

    def _obs(self):
        return {
            "state": np.zeros(2, np.float32),
            "goal": self.goal,
            "t": self.t,
            "images": {"scene": np.zeros((4, 4, 3), np.uint8)},
        }

    def step(self, action):
        self.t += 1
        self.log.append(("step", self.t, float(action[0])))
        ok = bool(np.allclose(action, self.goal))
        return (
            self._obs(),
            float(ok),
            ok,
            self.t >= self.limit,
            {"success": ok, "time_to_success": 0.1 * self.t if ok else None},
        )


class ChunkPolicy:
    """Stand-in policy: chunk step k of a plan made at env time t is the value 100 * t + k, and
    reaches the goal only for seeds in `solved` (at chunk step 3)."""

    def __init__(self, horizon: int = 16, solved=()):
        self.horizon, self.solved, self.batches = horizon, set(solved), []

    def infer_batch(self, observations):
        self.batches.append(len(observations))
        chunks = np.zeros((len(observations), self.horizon, 2), np.float32)
        for b, obs in enumerate(observations):
            chunks[b, :, 0] = 100 * obs["t"] + np.arange(self.horizon)
            if any(np.allclose(obs["goal"], np.random.default_rng(s).uniform(-1, 1, 2)) for s in self.solved):
                chunks[b, 3:] = obs["goal"]
        return chunks


def test_one_batched_inference_per_replanning_step_across_envs():
    policy = ChunkPolicy()
    results = run_trials(policy, ReachEnv, seeds=range(8), replan_steps=5, num_envs=4)
    assert [r.seed for r in results] == list(range(8))
    # 20-step episodes, replanning every 5 steps: 4 plans per trial, 4 envs planned together
    assert policy.batches == [4] * 8


def test_chunks_run_open_loop_for_replan_steps_then_replan_from_the_newest_observation():
    env = ReachEnv(limit=12)
    run_trials(ChunkPolicy(), lambda: env, seeds=[0], replan_steps=5, num_envs=1)
    actions = [a for kind, *rest in env.log if kind == "step" for a in rest[1:]]
    assert actions == [0, 1, 2, 3, 4, 500, 501, 502, 503, 504, 1000, 1001]


def test_trial_seed_sets_the_initial_conditions_and_success_is_recorded():
    results = run_trials(ChunkPolicy(solved=[3, 5]), ReachEnv, seeds=range(2, 8), replan_steps=8, num_envs=3)
    assert [r.success for r in results] == [False, True, False, True, False, False]
    solved = results[1]
    assert solved.seed == 3 and solved.steps == 4 and solved.time_to_success == pytest.approx(0.4)
    assert results[0].steps == 20 and results[0].time_to_success is None


def test_replan_steps_longer_than_the_horizon_is_a_config_error():
    with pytest.raises(ConfigError, match="replan-steps 20 exceeds"):
        run_trials(ChunkPolicy(horizon=16), ReachEnv, seeds=[0], replan_steps=20, num_envs=1)


def test_bad_counts_are_config_errors():
    with pytest.raises(ConfigError, match="--trials must be >= 1"):
        RolloutConfig(trials=0)
    with pytest.raises(ConfigError, match="--replan-steps"):
        RolloutConfig(replan_steps=0)


def test_per_trial_results_are_saved_as_csv_and_json(tmp_path):
    trials = run_trials(ChunkPolicy(solved=[1]), ReachEnv, seeds=range(3), replan_steps=8, num_envs=2)
    csv_path, json_path = TaskResult("panda", "reach", tuple(trials), replan_steps=8).save(tmp_path)
    rows = list(csv.DictReader(csv_path.open()))
    assert [row["seed"] for row in rows] == ["0", "1", "2"]
    assert [row["success"] for row in rows] == ["False", "True", "False"]
    data = json.loads(json_path.read_text())
    assert data["successes"] == 1 and data["trials"] == 3
    assert [t["success"] for t in data["per_trial"]] == [False, True, False]
    assert data["sr"] == pytest.approx(1 / 3) and data["ci_low"] < 1 / 3 < data["ci_high"]


def test_videos_are_written_for_the_requested_trials(tmp_path):
    record = lambda seed: tmp_path / f"seed{seed}.gif" if seed < 1 else None  # noqa: E731
    run_trials(ChunkPolicy(), ReachEnv, seeds=range(3), replan_steps=8, num_envs=2, record=record)
    assert [p.name for p in tmp_path.iterdir()] == ["seed0.gif"]
    assert (tmp_path / "seed0.gif").read_bytes()[:3] == b"GIF"


def test_progress_is_none_where_the_env_does_not_report_it():
    trials = run_trials(ChunkPolicy(), ReachEnv, seeds=range(2), replan_steps=8, num_envs=2)
    result = TaskResult("panda", "reach", tuple(trials), replan_steps=8)
    assert all(t.max_lift is None and t.min_target_distance is None for t in trials)
    assert result.lift_rate is None and result.summary()["progress"]["lifted"] is None


def test_lift_rate_counts_trials_that_lifted_at_least_the_lift_height():
    lifts = [0.0, LIFT_HEIGHT - 1e-3, LIFT_HEIGHT, 0.2]
    trials = tuple(TrialResult(i, False, None, 10, lift, 0.01 * i, 0.2) for i, lift in enumerate(lifts))
    result = TaskResult("panda", "reach", trials, replan_steps=8)
    assert (result.lift_rate.successes, result.lift_rate.trials) == (2, 4)
    assert result.median("min_target_distance") == pytest.approx(0.015)
    assert result.median("start_target_distance") == pytest.approx(0.2)
    assert result.summary()["progress"]["lifted"]["sr"] == 0.5
