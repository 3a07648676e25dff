"""Success-rate statistics of the paper (§Metrics): SR over N trials, Wilson score 95 % interval,
half-width Δ = (CI_upper - CI_lower) / 2, mean time-to-success, macro SR over embodiments.

Pooling rule (docs/design/evaluation.md): the average over several tasks is the pooled
proportion sum(k) / sum(n) with its own Wilson interval; with equal trials per task that equals
the mean of the task SRs, as the paper's "Avg" column.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from scipy.stats import binomtest

from morphformer.errors import ConfigError

CONFIDENCE = 0.95


def wilson_interval(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval (low, high) of a binomial proportion, as fractions in [0, 1]."""
    if trials < 1:
        raise ConfigError(f"a success rate needs at least one trial, got trials={trials}")
    if not 0 <= successes <= trials:
        raise ConfigError(f"successes must be in [0, trials={trials}], got {successes}")
    ci = binomtest(successes, trials).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def mcnemar_p(first_only: int, second_only: int) -> float:
    """McNemar's exact test of paired trials (the same scenes under two conditions): the two-sided
    binomial p of the discordant pairs, each condition succeeding where the other failed (1 without any)."""
    pairs = first_only + second_only
    return 1.0 if pairs == 0 else float(binomtest(first_only, pairs, 0.5).pvalue)


@dataclass(frozen=True)
class SuccessRate:
    """SR of one condition (a task, or several pooled) with its Wilson interval.

    `mean_time_to_success` is the mean over successful trials only (None without a success).
    """

    successes: int
    trials: int
    ci_low: float
    ci_high: float
    mean_time_to_success: float | None = None

    @property
    def sr(self) -> float:
        return self.successes / self.trials

    @property
    def half_width(self) -> float:
        """Δ of the paper's `SR ± Δ`."""
        return (self.ci_high - self.ci_low) / 2

    def to_dict(self) -> dict[str, float | int | None]:
        return {
            "sr": self.sr,
            "ci_low": self.ci_low,
            "ci_high": self.ci_high,
            "delta": self.half_width,
            "successes": self.successes,
            "trials": self.trials,
            "mean_time_to_success": self.mean_time_to_success,
        }


def success_rate(successes: Sequence[bool], times_to_success: Sequence[float | None] | None = None) -> SuccessRate:
    """SR of per-trial outcomes; `times_to_success[i]` is read only where `successes[i]`."""
    k, n = sum(map(bool, successes)), len(successes)
    low, high = wilson_interval(k, n)
    mean_time = None
    if times_to_success is not None:
        if len(times_to_success) != n:
            raise ConfigError(f"got {n} outcomes but {len(times_to_success)} times-to-success")
        times = [float(t) for ok, t in zip(successes, times_to_success, strict=True) if ok and t is not None]
        mean_time = sum(times) / len(times) if times else None
    return SuccessRate(k, n, low, high, mean_time)


def pooled(rates: Iterable[SuccessRate]) -> SuccessRate:
    """One SR over several conditions: sum(k) / sum(n), Wilson interval of the pooled counts;
    the time-to-success is the mean over all successful trials."""
    rates = list(rates)
    if not rates:
        raise ConfigError("cannot pool an empty set of success rates")
    k = sum(r.successes for r in rates)
    n = sum(r.trials for r in rates)
    timed = [(r.mean_time_to_success, r.successes) for r in rates if r.mean_time_to_success is not None]
    timed_successes = sum(w for _, w in timed)
    mean_time = sum(t * w for t, w in timed) / timed_successes if timed_successes else None
    return SuccessRate(k, n, *wilson_interval(k, n), mean_time)


def macro_sr(per_embodiment: Mapping[str, SuccessRate]) -> float:
    """Macro SR = mean over embodiments of each embodiment's SR (paper: (SR_Panda + SR_SO101) / 2)."""
    if not per_embodiment:
        raise ConfigError("macro SR needs at least one embodiment")
    return sum(r.sr for r in per_embodiment.values()) / len(per_embodiment)
