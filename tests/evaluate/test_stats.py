"""Success-rate statistics: the Wilson score interval, Δ, time-to-success, pooling, macro SR."""

import math

import pytest

from morphformer.errors import ConfigError
from morphformer.evaluate.stats import macro_sr, mcnemar_p, pooled, success_rate, wilson_interval


def wilson_by_hand(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


@pytest.mark.parametrize("k,n", [(0, 10), (10, 10), (1, 3), (59, 300), (150, 300), (299, 300), (7, 20)])
def test_wilson_interval_matches_the_closed_form(k, n):
    low, high = wilson_interval(k, n)
    want_low, want_high = wilson_by_hand(k, n)
    assert low == pytest.approx(max(want_low, 0.0), abs=1e-9)
    assert high == pytest.approx(min(want_high, 1.0), abs=1e-9)


def test_wilson_interval_at_zero_and_all_successes_touches_the_bound():
    low, high = wilson_interval(0, 20)
    assert low == 0.0 and 0.15 < high < 0.18  # z^2 / (n + z^2) = 0.1612
    low, high = wilson_interval(20, 20)
    assert high == 1.0 and 1 - low == pytest.approx(0.1612, abs=1e-3)


def test_paper_row_is_reproduced():
    # Table 2 baseline, Task 1: 18.3 +- 4.4 at n = 300 (55 successes)
    rate = success_rate([True] * 55 + [False] * 245)
    assert round(100 * rate.sr, 1) == 18.3
    assert round(100 * rate.half_width, 1) == 4.4


def test_mean_time_to_success_counts_successes_only():
    rate = success_rate([True, False, True, False], [2.0, 9.0, 4.0, None])
    assert rate.successes == 2 and rate.trials == 4
    assert rate.mean_time_to_success == pytest.approx(3.0)
    assert success_rate([False, False], [None, None]).mean_time_to_success is None


def test_pooled_rate_sums_counts_and_weights_times_by_successes():
    a = success_rate([True] * 3 + [False] * 7, [1.0] * 3 + [None] * 7)
    b = success_rate([True] * 1 + [False] * 9, [5.0] + [None] * 9)
    both = pooled([a, b])
    assert (both.successes, both.trials) == (4, 20)
    assert (both.ci_low, both.ci_high) == wilson_interval(4, 20)
    assert both.mean_time_to_success == pytest.approx((3 * 1.0 + 5.0) / 4)


def test_macro_sr_is_the_mean_over_embodiments_not_over_trials():
    panda = success_rate([True] * 9 + [False] * 1)  # 0.9 over 10
    so101 = success_rate([True] * 10 + [False] * 90)  # 0.1 over 100
    assert macro_sr({"panda": panda, "so101": so101}) == pytest.approx(0.5)
    assert pooled([panda, so101]).sr == pytest.approx(19 / 110)


def test_no_trials_is_a_config_error():
    with pytest.raises(ConfigError, match="at least one trial"):
        success_rate([])
    with pytest.raises(ConfigError):
        wilson_interval(5, 3)


def test_mcnemar_is_the_exact_binomial_test_of_the_discordant_pairs():
    assert mcnemar_p(0, 0) == 1.0
    assert mcnemar_p(10, 0) == pytest.approx(2 * 0.5**10)
    assert mcnemar_p(3, 3) == pytest.approx(1.0)
