"""A random policy almost never succeeds, in absolute mode (uniform joint targets within the limits)
and in the env's default mode (uniform in its action space: joint velocities for the Panda).

Physics differs slightly between machines, so one lucky episode must not flip the test: over
EPISODES seeded episodes per task the observed rate stays under 2 % and the Wilson 95 % upper
bound under 5 %, i.e. at most 2 successes in 150. Measured rates (docs/design/sim.md) are
<= 0.33 % (flailing arms sometimes fling the object into the container), which fails this test
with probability ~1 % at most."""

from __future__ import annotations

import numpy as np
import pytest

from morphformer.sim import make_env
from morphformer.sim.derive import rig_for
from morphformer.sim.tasks import BASE_TASKS, TASKS

EPISODES = 150  # per task, split evenly between absolute and the default mode
# The UR5e's and iiwa's can_in_mug share cube_in_bowl's scenes and arm: measured in docs/design/sim.md
# (0/150 for the UR5e), not in CI, which flails at their bowl only to stay short.
MEASURED_ONLY = {("ur5e", "can_in_mug"), ("iiwa", "can_in_mug")}
# The base corpus (`sim_base`'s tasks) is training data, not a benchmark score: the bound is for the
# tasks that studies evaluate on, and 150 flailing episodes of each base task would add 6 min to CI.
BASE = {(t.embodiment, t.name) for t in BASE_TASKS}


def wilson_upper(successes: int, n: int, z: float = 1.96) -> float:
    """Upper end of the Wilson score interval of a binomial rate."""
    p = successes / n
    centre, half = p + z**2 / (2 * n), z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    return (centre + half) / (1 + z**2 / n)


def random_successes(embodiment: str, task: str, action_mode: str, seeds: range) -> int:
    env = make_env(embodiment, task, obs_mode="state", render_mode=None, action_mode=action_mode)
    rng = np.random.default_rng(seeds.start)
    low, high = env.action_space.low, env.action_space.high
    successes = 0
    for seed in seeds:
        env.reset(seed=seed)
        for _ in range(env.max_episode_steps):
            _, _, terminated, truncated, _ = env.step(rng.uniform(low, high))
            if terminated or truncated:
                break
        successes += bool(terminated)
    return successes


def test_wilson_upper_bound():
    assert wilson_upper(0, 150) == pytest.approx(0.0250, abs=1e-4)
    assert wilson_upper(2, 150) < 0.05 < wilson_upper(3, 150)


@pytest.mark.parametrize(("embodiment", "task"), sorted(set(TASKS) - MEASURED_ONLY - BASE))
def test_random_policy_succeeds_on_under_2_percent(embodiment, task):
    half = EPISODES // 2
    modes = ("absolute", rig_for(embodiment).action_mode)  # absolute rigs run absolute twice, other seeds
    successes = sum(
        random_successes(embodiment, task, mode, range(i * half, (i + 1) * half)) for i, mode in enumerate(modes)
    )
    assert successes / EPISODES < 0.02 and wilson_upper(successes, EPISODES) < 0.05, successes
