"""How precisely must a policy know where the objects are? A state-track policy given wrong positions.

The image track's localisation heads find the objects to 1-6 cm (`bench/policy_localization.py`).
Whether that error is what keeps the image track below the state track is measured here from
the other side: a state-track checkpoint (it reads `observation.environment_state`, the exact
object and target poses) is evaluated on the held-out seeds with its object's xy, and optionally
its target's, shifted by an error that stays fixed through each trial, as a head's error on one
layout does. The error is a 2-D Gaussian scaled so that its median length is the given value
(sigma = median / sqrt(2 ln 2)), drawn from the trial's seed: every policy gets the same errors.

    OMP_NUM_THREADS=1 python bench/position_noise.py --checkpoint runs/long/sim_panda_so101_baseline \
        [--object-cm 0,1,2,4] [--target-cm 0] [--tasks panda:cube_in_bowl,...] [--trials 50] [--json]

Prints the SR with its Wilson 95 % interval per task and error size, and the macro SR (the mean
over embodiments); with --json, one JSON object as the last line.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import argparse
import json
import math

import gymnasium
import numpy as np

from morphformer.sim.env import ENV_STATE_NAMES

OBJECT_XY, TARGET_XY = (slice(i, i + 2) for i in map(ENV_STATE_NAMES.index, ("object_x", "target_x")))


class ShiftedPositions(gymnasium.Wrapper):
    """Adds a per-trial xy error (m) to the object's and the target's positions in `environment_state`."""

    def __init__(self, env, object_sigma: float, target_sigma: float):
        super().__init__(env)
        self.sigmas = (object_sigma, target_sigma)
        self.error = np.zeros(len(ENV_STATE_NAMES), np.float32)

    def reset(self, *, seed=None, options=None):
        rng = np.random.default_rng([seed or 0, 7919])  # the trial's seed: the same errors for every policy
        self.error = np.zeros(len(ENV_STATE_NAMES), np.float32)
        for dims, sigma in zip((OBJECT_XY, TARGET_XY), self.sigmas, strict=True):
            self.error[dims] = rng.normal(0.0, sigma, 2)
        obs, info = self.env.reset(seed=seed, options=options)
        return self.shift(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.shift(obs), reward, terminated, truncated, info

    def shift(self, obs):
        return {**obs, "environment_state": obs["environment_state"] + self.error}


def sigma_of_median(median_cm: float) -> float:
    """The median length of a 2-D Gaussian error is sigma * sqrt(2 ln 2): cm -> sigma in m."""
    return median_cm / 100 / math.sqrt(2 * math.log(2))


def run(policy, embodiment: str, task: str, trials: int, object_cm: float, target_cm: float):
    import torch

    from morphformer.evaluate.rollout import RolloutConfig, run_trials, sim_env_factory
    from morphformer.evaluate.stats import success_rate

    torch.manual_seed(0)  # the flow-matching noise; the errors come from the trial seeds
    sigmas = (sigma_of_median(object_cm), sigma_of_median(target_cm))
    config = RolloutConfig(trials=trials)
    make_env = sim_env_factory(embodiment, task, config, policy)  # the env `morphformer eval` gives this policy

    def make():
        return ShiftedPositions(make_env(), *sigmas)

    results = run_trials(policy, make, config.seeds(), config.replan_steps, config.num_envs)
    return success_rate([r.success for r in results])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", required=True, help="a state-track step or run folder of `morphformer train`")
    parser.add_argument("--object-cm", default="0,1,2,4", help="median xy errors of the object, cm (comma list)")
    parser.add_argument("--target-cm", type=float, default=0.0, help="median xy error of the target, cm")
    parser.add_argument("--tasks", default="", help="embodiment:task,... (default: the checkpoint's datasets' tasks)")
    parser.add_argument("--trials", type=int, default=50, help="held-out trials per task and error (seeds 0..)")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = parser.parse_args()
    try:
        object_cms = [float(v) for v in args.object_cm.split(",")]
    except ValueError:
        raise SystemExit(f"--object-cm must be a comma list of numbers, got {args.object_cm!r}") from None
    if min(object_cms) < 0 or args.target_cm < 0 or args.trials < 1:
        raise SystemExit("--object-cm and --target-cm must be >= 0 and --trials >= 1")

    import torch

    from morphformer.evaluate.stats import macro_sr, pooled
    from morphformer.policy import load_policy
    from morphformer.train.checkpoint import resolve_checkpoint, saved_config
    from morphformer.train.pretrain_vision import parse_tasks, tasks_of

    torch.set_num_threads(1)
    directory = resolve_checkpoint(args.checkpoint)
    config = saved_config(directory)
    if not (config.model.env_state_dim or config.model.env_state_in_prompt):
        raise SystemExit(f"{args.checkpoint}: the policy does not read the environment state (not a state-track run)")
    tasks = parse_tasks(args.tasks) if args.tasks else tasks_of(config.datasets)
    policies = {e: load_policy(directory, embodiment=e) for e in dict.fromkeys(e for e, _ in tasks)}
    report = {"checkpoint": str(directory), "trials": args.trials, "target_cm": args.target_cm, "object_cm": {}}
    for cm in object_cms:
        rates = {f"{e}/{t}": run(policies[e], e, t, args.trials, cm, args.target_cm) for e, t in tasks}
        per_embodiment = {e: pooled(r for key, r in rates.items() if key.startswith(f"{e}/")) for e in policies}
        macro = macro_sr(per_embodiment)
        report["object_cm"][str(cm)] = {"tasks": {k: r.to_dict() for k, r in rates.items()}, "macro_sr": macro}
        cells = ", ".join(
            f"{k} {100 * r.sr:.0f} % [{100 * r.ci_low:.0f}, {100 * r.ci_high:.0f}]" for k, r in rates.items()
        )
        print(f"object error {cm} cm (target {args.target_cm} cm): {cells}; macro {100 * macro:.1f} %", flush=True)
    if args.json:
        print(json.dumps(report))


if __name__ == "__main__":
    main()
