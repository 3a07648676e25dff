"""How often the verdict rule (study/verdicts.py) says what, on simulated studies whose truth is known.

Each simulated study has two conditions trained on `seeds` training seeds. A run's true SR is
BASE + effect (left condition only) + seed noise of SD SEED_SD, independent per condition and seed;
its outcome is TASKS x TRIALS binomial trials at that SR. The rule sees only the counts, as in a
real study."""

import math
from collections import Counter

import numpy as np

from morphformer.evaluate.stats import SuccessRate
from morphformer.study.definitions import Claim
from morphformer.study.verdicts import CONTRADICTED, NO_EFFECT, REPRODUCED, judge, minimum_detectable_effect

BASE, SEED_SD, TASKS, TRIALS, DELTA = 0.5, 0.05, 3, 300, 0.05
STRICT = Claim("left", ">", "right", "left > right")
NO_WORSE = Claim("left", ">=", "right", "left no worse than right")
# SD of a paired difference: two seeds' noise and two binomial draws at SR about BASE
SD_DIFFERENCE = math.sqrt(2 * (SEED_SD**2 + BASE * (1 - BASE) / (TASKS * TRIALS)))


def simulate(claim, effect, seeds, studies, rng):
    """Fractions of the simulated studies per verdict."""
    true_sr = BASE + rng.normal(0.0, SEED_SD, (studies, 2, seeds))
    true_sr[:, 0] += effect
    successes = rng.binomial(TASKS * TRIALS, np.clip(true_sr, 0.0, 1.0))
    counts = Counter()
    for left, right in successes:
        # judge reads the counts only; the Wilson bounds (0, 1) are placeholders
        by_seed = [
            {seed: SuccessRate(int(k), TASKS * TRIALS, 0.0, 1.0) for seed, k in enumerate(row)} for row in (left, right)
        ]
        counts[judge(claim, *by_seed, margin=DELTA).outcome] += 1
    return {outcome: n / studies for outcome, n in counts.items()}


def tolerance(rate, studies):
    """Three standard errors of a rate estimated from `studies` simulated studies."""
    return 3 * math.sqrt(rate * (1 - rate) / studies)


def test_without_a_true_effect_a_claim_is_falsely_decided_at_most_5_percent_of_the_time():
    rng, studies = np.random.default_rng(0), 2000
    for seeds in (2, 3, 6, 10):
        rates = simulate(STRICT, 0.0, seeds, studies, rng)
        false = rates.get(REPRODUCED, 0) + rates.get(CONTRADICTED, 0)
        assert false <= 0.05 + tolerance(0.05, studies), (seeds, rates)
        for side in (REPRODUCED, CONTRADICTED):
            assert rates.get(side, 0) <= 0.025 + tolerance(0.025, studies), (seeds, side, rates)


def test_no_worse_than_is_falsely_reproduced_at_the_margin_and_falsely_contradicted_at_zero_rarely():
    rng, studies = np.random.default_rng(1), 2000
    for seeds in (3, 10):
        at_margin = simulate(NO_WORSE, -DELTA, seeds, studies, rng)  # left truly worse by δ
        assert at_margin.get(REPRODUCED, 0) <= 0.025 + tolerance(0.025, studies), (seeds, at_margin)
        equal = simulate(NO_WORSE, 0.0, seeds, studies, rng)
        assert equal.get(CONTRADICTED, 0) <= 0.025 + tolerance(0.025, studies), (seeds, equal)


def test_power_to_reproduce_a_true_10_point_effect_rises_with_the_seeds():
    rng, studies = np.random.default_rng(2), 1000
    power = [simulate(STRICT, 0.10, seeds, studies, rng).get(REPRODUCED, 0) for seeds in (3, 6, 10)]
    assert power[0] + 0.1 < power[1] and power[1] + 0.1 < power[2], power
    assert power[2] >= 0.8 - tolerance(0.8, studies)  # 10 points is above the MDE at 10 seeds


def test_a_true_effect_of_the_mde_is_reproduced_with_80_percent_power():
    rng, studies = np.random.default_rng(3), 2000
    for seeds in (3, 6):
        mde = minimum_detectable_effect(SD_DIFFERENCE, seeds)
        power = simulate(STRICT, mde, seeds, studies, rng).get(REPRODUCED, 0)
        assert abs(power - 0.8) <= tolerance(0.8, studies), (seeds, mde, power)


def test_no_effect_as_large_as_delta_needs_many_seeds_and_rarely_meets_a_true_effect_of_delta_or_more():
    rng, studies = np.random.default_rng(4), 1000
    assert simulate(STRICT, 0.0, 30, studies, rng).get(NO_EFFECT, 0) > 0.6
    assert simulate(STRICT, 0.0, 3, studies, rng).get(NO_EFFECT, 0) < 0.05  # 3 seeds: intervals wider than ±δ
    for seeds in (3, 10, 30):
        # an equivalence test at 2.5 % per side: at most 2.5 % at a true effect of δ, far less at 2δ (not never:
        # with 3 seeds the SD estimate is sometimes tiny)
        assert simulate(STRICT, DELTA, seeds, studies, rng).get(NO_EFFECT, 0) <= 0.025 + tolerance(0.025, studies)
        assert simulate(STRICT, 2 * DELTA, seeds, studies, rng).get(NO_EFFECT, 0) <= 0.01, seeds
