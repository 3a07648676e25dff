"""The verdict rule (study/verdicts.py): Wilson intervals decide, seeds that disagree veto."""

from morphformer.evaluate.stats import SuccessRate, wilson_interval
from morphformer.study.definitions import Claim
from morphformer.study.verdicts import (
    CONTRADICTED,
    FLIPS,
    NOT_RESOLVED,
    PENDING,
    REPRODUCED,
    difference_sentence,
    judge,
    sentence,
)


def rate(successes, trials=300):
    return SuccessRate(successes, trials, *wilson_interval(successes, trials))


KT_OVER_BASELINE = Claim("kt", ">", "baseline", "KT > baseline")


def test_disjoint_intervals_in_the_claimed_direction_reproduce_it():
    verdict = judge(KT_OVER_BASELINE, {0: rate(108)}, {0: rate(59)})  # the paper's 36.0 vs 19.7
    assert verdict.outcome == REPRODUCED
    assert verdict.left.ci_low > verdict.right.ci_high


def test_disjoint_intervals_the_other_way_contradict_it():
    assert judge(KT_OVER_BASELINE, {0: rate(59)}, {0: rate(108)}).outcome == CONTRADICTED


def test_overlapping_intervals_do_not_resolve_it():
    assert judge(KT_OVER_BASELINE, {0: rate(111)}, {0: rate(108)}).outcome == NOT_RESOLVED  # 37.0 vs 36.0


def test_less_than_is_the_mirror_of_greater_than():
    soft_below_full = Claim("kt_soft", "<", "kt_full", "Soft < hard masks")
    assert judge(soft_below_full, {0: rate(60)}, {0: rate(110)}).outcome == REPRODUCED
    assert judge(soft_below_full, {0: rate(110)}, {0: rate(60)}).outcome == CONTRADICTED


def test_no_worse_than_holds_within_the_noise_and_fails_only_when_clearly_worse():
    mix_no_worse = Claim("kt_mix", ">=", "kt", "Mix >= none > Full")
    assert judge(mix_no_worse, {0: rate(111)}, {0: rate(108)}).outcome == REPRODUCED
    assert judge(mix_no_worse, {0: rate(105)}, {0: rate(108)}).outcome == NOT_RESOLVED
    assert judge(mix_no_worse, {0: rate(60)}, {0: rate(108)}).outcome == CONTRADICTED


def test_an_ordering_that_flips_between_seeds_is_not_reproduced_even_when_the_pool_resolves_it():
    left, right = {0: rate(200), 1: rate(50)}, {0: rate(40), 1: rate(60)}  # pooled 250/600 vs 100/600
    verdict = judge(KT_OVER_BASELINE, left, right)
    assert verdict.left.ci_low > verdict.right.ci_high  # the pooled intervals alone would reproduce it
    assert verdict.outcome == FLIPS and verdict.flips
    assert [seed for seed, _, _ in verdict.per_seed] == [0, 1]


def test_no_worse_than_is_judged_on_the_pooled_rates_even_when_the_seeds_disagree():
    comparable = Claim("ours", ">=", "baseline", "comparable performance on SO101")
    left, right = {0: rate(140), 1: rate(200)}, {0: rate(186), 1: rate(150)}  # 340/600 vs 336/600
    assert judge(comparable, left, right).outcome == REPRODUCED
    assert judge(comparable, {0: rate(60), 1: rate(110)}, {0: rate(180), 1: rate(100)}).outcome == CONTRADICTED


def test_seeds_that_agree_keep_the_pooled_verdict():
    verdict = judge(KT_OVER_BASELINE, {0: rate(110), 1: rate(100)}, {0: rate(60), 1: rate(55)})
    assert verdict.outcome == REPRODUCED
    assert verdict.left.trials == 600  # pooled over the seeds


def test_a_claim_on_a_condition_without_results_is_pending():
    assert judge(KT_OVER_BASELINE, {}, {0: rate(59)}).outcome == PENDING


def test_the_sentence_states_the_verdict_and_its_numbers():
    labels = {"kt": "KT", "baseline": "pi0.5"}
    text = sentence(judge(KT_OVER_BASELINE, {0: rate(108)}, {0: rate(59)}), labels)
    assert text.startswith('KT > pi0.5 (paper: "KT > baseline"): **reproduced**.')
    assert "36.0 % [" in text and "(108/300)" in text and "(59/300)" in text
    flips = sentence(judge(KT_OVER_BASELINE, {0: rate(200), 1: rate(50)}, {0: rate(40), 1: rate(60)}), labels)
    assert (
        "**not reproduced**, the ordering flips between training seeds" in flips
        and "per seed 66.7 vs 13.3, 16.7 vs 20.0" in flips
    )
    assert "the 95 % intervals overlap" in sentence(judge(KT_OVER_BASELINE, {0: rate(111)}, {0: rate(108)}), labels)
    assert "(KT not run yet)" in sentence(judge(KT_OVER_BASELINE, {}, {0: rate(59)}), labels)


def test_a_comparison_is_worded_as_a_difference_not_a_verdict_on_a_claim():
    labels = {"mix": "Mixture", "alone": "Panda alone"}
    transfer = Claim("mix", ">", "alone", "transfer if higher, interference if lower", metric="panda")
    lower = difference_sentence(judge(transfer, {0: rate(59)}, {0: rate(108)}), labels)
    assert lower.startswith(
        "Mixture against Panda alone, panda (transfer if higher, interference if lower): **lower**."
    )
    assert "**higher**" in difference_sentence(judge(transfer, {0: rate(108)}, {0: rate(59)}), labels)
    assert "**not resolved, the 95 % intervals overlap**" in difference_sentence(
        judge(transfer, {0: rate(111)}, {0: rate(108)}), labels
    )
    flips = difference_sentence(judge(transfer, {0: rate(200), 1: rate(50)}, {0: rate(40), 1: rate(60)}), labels)
    assert "flips between training seeds" in flips and "per seed 66.7 vs 13.3" in flips
