"""The verdict rule (study/verdicts.py): paired differences over training seeds, a t-interval, δ."""

import math

import pytest
from scipy import stats

from morphformer.evaluate.stats import SuccessRate, wilson_interval
from morphformer.study.definitions import Claim
from morphformer.study.verdicts import (
    CONTRADICTED,
    NO_EFFECT,
    NOT_RESOLVED,
    ONE_SEED,
    PENDING,
    REPRODUCED,
    difference_sentence,
    judge,
    minimum_detectable_effect,
    paired_difference,
    pooled_sd,
    seeds_for,
    sentence,
)

TRIALS = 1000
DELTA = 0.05
KT_OVER_BASELINE = Claim("kt", ">", "baseline", "KT > baseline")
MIX_NO_WORSE = Claim("kt_mix", ">=", "kt", "Mix >= none > Full")
LABELS = {"kt": "KT", "baseline": "pi0.5", "kt_mix": "KT + Mix"}


def rates(*percent):
    """Per training seed 0, 1, ...: an SR of `percent` % over TRIALS trials."""
    return {
        seed: SuccessRate(round(p * TRIALS / 100), TRIALS, *wilson_interval(round(p * TRIALS / 100), TRIALS))
        for seed, p in enumerate(percent)
    }


def outcome(claim, left, right):
    return judge(claim, rates(*left), rates(*right), margin=DELTA).outcome


def test_the_interval_is_scipys_student_t_interval_of_the_paired_differences():
    left, right = {0: 0.60, 1: 0.52, 2: 0.57, 7: 0.9}, {0: 0.50, 1: 0.49, 2: 0.55, 3: 0.1}
    difference = paired_difference(left, right)
    assert difference.seeds == (0, 1, 2)  # only the seeds both have
    reference = stats.ttest_1samp([0.10, 0.03, 0.02], 0.0).confidence_interval(0.95)
    assert (difference.low, difference.high) == pytest.approx((reference.low, reference.high))
    assert difference.mean == pytest.approx(0.05) and difference.sd == pytest.approx(math.sqrt(0.0019))
    assert difference.p_value == pytest.approx(stats.ttest_1samp([0.10, 0.03, 0.02], 0.0).pvalue)


def test_an_interval_above_zero_reproduces_a_strict_claim_and_below_zero_contradicts_it():
    assert outcome(KT_OVER_BASELINE, (60, 58, 63), (50, 49, 52)) == REPRODUCED
    assert outcome(KT_OVER_BASELINE, (50, 49, 52), (60, 58, 63)) == CONTRADICTED


def test_an_interval_inside_the_margin_is_no_effect_as_large_as_delta():
    verdict = judge(KT_OVER_BASELINE, rates(50.5, 51, 49, 50), rates(50, 50, 50, 50), margin=DELTA)
    assert verdict.outcome == NO_EFFECT
    assert -DELTA < verdict.difference.low < 0 < verdict.difference.high < DELTA
    assert "**no effect as large as δ = 5 points**" in sentence(verdict, LABELS)


def test_an_interval_across_zero_and_beyond_the_margin_is_not_resolved():
    # the seeds disagree: +20 points at seed 0, -15 at seed 1
    assert outcome(KT_OVER_BASELINE, (70, 48), (50, 63)) == NOT_RESOLVED


def test_less_than_is_the_mirror_of_greater_than():
    soft_below_full = Claim("kt_soft", "<", "kt_full", "Soft < hard masks")
    assert outcome(soft_below_full, (50, 49, 52), (60, 58, 63)) == REPRODUCED
    assert outcome(soft_below_full, (60, 58, 63), (50, 49, 52)) == CONTRADICTED
    assert outcome(Claim("a", "<=", "b", "a no better"), (60, 58, 63), (50, 49, 52)) == CONTRADICTED


def test_no_worse_than_is_a_non_inferiority_test_at_the_margin():
    assert outcome(MIX_NO_WORSE, (50, 51, 49, 50), (50.5, 50, 51, 49)) == REPRODUCED  # any loss below δ
    assert outcome(MIX_NO_WORSE, (60, 58, 63), (50, 49, 52)) == REPRODUCED  # better is no worse
    assert outcome(MIX_NO_WORSE, (50, 49, 52), (60, 58, 63)) == CONTRADICTED
    assert outcome(MIX_NO_WORSE, (48, 49, 47.5, 48), (50, 50.5, 50, 50)) == CONTRADICTED  # worse, if by less than δ
    assert outcome(MIX_NO_WORSE, (45, 56), (50, 50)) == NOT_RESOLVED  # a loss beyond δ not excluded


def test_one_seed_gives_no_verdict_but_the_point_estimate_and_trial_level_intervals():
    verdict = judge(KT_OVER_BASELINE, rates(36.0), rates(19.7), margin=DELTA)
    assert verdict.outcome == ONE_SEED and verdict.difference is None
    text = sentence(verdict, LABELS)
    assert text.startswith(
        'KT > pi0.5 (paper: "KT > baseline"): **one seed: no verdict**. KT minus pi0.5: +16.3 points'
    )
    assert "+16.3 points at training seed 0, the only one in common." in text
    assert "trial-level precision only: 36.0 % [" in text
    # two seeds each but only one in common: still no verdict, and the point estimate is that seed's
    left, right = rates(60, 62), {1: rates(0, 40)[1], 2: rates(0, 0, 41)[2]}
    verdict = judge(KT_OVER_BASELINE, left, right, margin=DELTA)
    text = sentence(verdict, LABELS)
    assert verdict.outcome == ONE_SEED and "+22.0 points at training seed 1" in text
    # the pooled rates cover the seed in common only, the same data and scenes for both
    assert "Pooled over seed 1, trial-level precision only: 62.0 % [" in text and "(400/1000)." in text
    apart = judge(KT_OVER_BASELINE, {0: left[0]}, {2: right[2]}, margin=DELTA)
    assert apart.outcome == ONE_SEED and "+19.0 points pooled, no training seed in common" in sentence(apart, LABELS)


def test_a_claim_on_a_condition_without_results_is_pending():
    verdict = judge(KT_OVER_BASELINE, {}, rates(59), margin=DELTA)
    assert verdict.outcome == PENDING
    assert sentence(verdict, LABELS).endswith("**no results yet** (KT not run yet).")


def test_the_sentence_gives_the_paired_difference_its_interval_sd_and_mde():
    verdict = judge(KT_OVER_BASELINE, rates(59.2, 54.2), rates(53.2, 65.4), margin=DELTA)
    text = sentence(verdict, LABELS)
    d = verdict.difference
    assert text.startswith(
        'KT > pi0.5 (paper: "KT > baseline"): **not resolved**. KT minus pi0.5, paired over 2 seeds:'
    )
    assert f"-2.6 points, 95 % CI [{100 * d.low:+.1f}, {100 * d.high:+.1f}]" in text
    assert "between-seed SD of the difference 12.2 points" in text
    assert f"MDE (80 % power) {100 * minimum_detectable_effect(d.sd, 2):.1f} points at 2 seeds" in text
    assert f"7 points would need {seeds_for(d.sd)}." in text
    assert "Per seed 59.2 vs 53.2, 54.2 vs 65.4." in text and "(592/1000)" not in text
    assert "Pooled over seeds 0, 1, trial-level precision only:" in text and "(1134/2000)" in text


def test_a_comparison_is_worded_as_a_difference():
    transfer = Claim("mix", ">", "alone", "transfer if higher, interference if lower", metric="panda")
    labels = {"mix": "Mixture", "alone": "Panda alone"}

    def worded(left, right):
        return difference_sentence(judge(transfer, rates(*left), rates(*right), margin=DELTA), labels)

    assert worded((50, 49, 52), (60, 58, 63)).startswith(
        "Mixture against Panda alone, panda (transfer if higher, interference if lower): **lower**."
    )
    assert "**higher**" in worded((60, 58, 63), (50, 49, 52))
    assert "**no difference as large as δ = 5 points**" in worded((50.5, 51, 49, 50), (50, 50, 50, 50))
    assert "**not resolved**" in worded((70, 48), (50, 63))
    assert "**one seed: no verdict**" in worded((70,), (50,))


def test_the_mde_falls_with_the_seeds_towards_the_normal_approximation():
    sd = 0.06
    mdes = [minimum_detectable_effect(sd, n) for n in (2, 3, 5, 10, 30)]
    assert mdes == sorted(mdes, reverse=True)
    z = stats.norm.ppf(0.975) + stats.norm.ppf(0.8)
    assert minimum_detectable_effect(sd, 2000) == pytest.approx(z * sd / math.sqrt(2000), rel=1e-3)
    assert minimum_detectable_effect(sd, 3) > 1.05 * z * sd / math.sqrt(3)  # few seeds: far above it


def test_seeds_for_is_the_fewest_seeds_reaching_the_target():
    for sd in (0.03, 0.06, 0.12):
        n = seeds_for(sd, 0.07)
        assert minimum_detectable_effect(sd, n) <= 0.07 < (minimum_detectable_effect(sd, n - 1) if n > 2 else 1)
    assert seeds_for(0.0) == 2


def test_pooled_sd_weights_each_difference_by_its_degrees_of_freedom():
    a = paired_difference({0: 0.5, 1: 0.6}, {0: 0.5, 1: 0.5})  # sd 0.0707, df 1
    b = paired_difference({0: 0.5, 1: 0.5, 2: 0.5}, {0: 0.4, 1: 0.5, 2: 0.6})  # sd 0.1, df 2
    sd, df = pooled_sd([a, b])
    assert df == 3 and sd == pytest.approx(math.sqrt((1 * 0.005 + 2 * 0.01) / 3))
    assert math.isnan(pooled_sd([])[0])
