"""A verdict per claimed ordering, by the unit of replication: the training seed.

The same seed index gives both conditions of a claim the same data and the same evaluation scenes,
so the design is paired: d_k = SR_left(k) - SR_right(k) on the seeds both have, their mean, and the
Student t 95 % interval of that mean over the seeds. In the claimed direction (`a > b`; `a < b` is
its mirror), with δ the study's margin:
- reproduced: the interval lies above 0;
- contradicted: it lies below 0;
- no effect as large as δ: it lies inside (-δ, +δ) (an equivalence test, at 2.5 % per side);
- not resolved: otherwise.
`a >= b` reads "a no worse than b", a non-inferiority test at margin δ: contradicted when the interval
lies below 0 (a measurably worse), else reproduced when its lower bound is above -δ (any loss is
smaller than δ), else not resolved.
Fewer than two seeds in common give no interval, so no verdict ("one seed: no verdict"): the point
estimate and the trial-level Wilson intervals only. Wilson intervals treat every trial as independent
and know nothing of seed-to-seed variation, so they never decide.

The minimum detectable effect (MDE) is the smallest true mean difference that a two-sided 5 % paired
t-test over n seeds detects with 80 % power, at SD s of the differences: from the noncentral t,
P(T > t_{0.975, n-1}) = 0.8 with T ~ t(n-1, noncentrality MDE * sqrt(n) / s). Rejections the other
way are left out of the power (below 1e-5 at 80 %).

Each claim is its own 5 % test (the issue's per-claim error rate); `study report` adds how many of a
study's directional claims chance alone would reproduce or contradict, and the Benjamini-Hochberg q
of each such verdict (scipy's `false_discovery_control`), so one verdict among many is read as that.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from morphformer.evaluate.stats import CONFIDENCE, SuccessRate, pooled
from morphformer.study.definitions import AVG, Claim

REPRODUCED = "reproduced"
CONTRADICTED = "contradicted"
NO_EFFECT = "no effect as large as δ"
NOT_RESOLVED = "not resolved"
ONE_SEED = "one seed: no verdict"
PENDING = "no results yet"
POWER = 0.8
TARGET_MDE = 0.07  # the headline claims' planning target (issue 30): seeds enough for an MDE of 7 points
_CLAIMED_SIGN = {">": 1, ">=": 1, "<": -1, "<=": -1}


@dataclass(frozen=True)
class PairedDifference:
    """left - right SR (fractions) over the training `seeds` both conditions have: the mean, the SD
    between seeds, and the 95 % Student t-interval [low, high] of the mean."""

    seeds: tuple[int, ...]
    mean: float
    sd: float
    low: float
    high: float

    @property
    def n(self) -> int:
        return len(self.seeds)

    @property
    def p_value(self) -> float:
        """Two-sided p of the paired t-test of a mean of 0: below 5 % exactly when the interval excludes 0."""
        if self.sd == 0:
            return 0.0 if self.mean else 1.0
        return float(2 * stats.t.sf(abs(self.mean) * math.sqrt(self.n) / self.sd, self.n - 1))


def paired_difference(left: Mapping[int, float], right: Mapping[int, float]) -> PairedDifference | None:
    """`left`, `right`: per training seed, an SR. None with fewer than two seeds in common."""
    seeds = tuple(sorted(set(left) & set(right)))
    if len(seeds) < 2:
        return None
    d = np.array([left[seed] - right[seed] for seed in seeds])
    mean, sd = float(d.mean()), float(d.std(ddof=1))
    half = _t_quantile(len(seeds) - 1, 0.5 + CONFIDENCE / 2) * sd / math.sqrt(len(seeds))
    return PairedDifference(seeds, mean, sd, mean - half, mean + half)


@functools.cache
def _t_quantile(df: int, q: float) -> float:
    return float(stats.t.ppf(q, df))


def outcome(op: str, difference: PairedDifference, margin: float) -> str:
    """The verdict of `left op right` on its paired difference; `margin` δ as a fraction."""
    low, high = sorted((_CLAIMED_SIGN[op] * difference.low, _CLAIMED_SIGN[op] * difference.high))
    if high < 0:
        return CONTRADICTED
    if op in (">=", "<="):
        return REPRODUCED if low > -margin else NOT_RESOLVED
    if low > 0:
        return REPRODUCED
    return NO_EFFECT if -margin < low and high < margin else NOT_RESOLVED


@functools.cache
def _noncentrality(n: int) -> float:
    """The noncentrality at which a two-sided 5 % t-test over n seeds rejects with 80 % power."""
    df = n - 1
    critical = _t_quantile(df, 0.5 + CONFIDENCE / 2)
    return float(optimize.brentq(lambda nc: stats.nct.sf(critical, df, nc) - POWER, 0.0, 100.0))


def minimum_detectable_effect(sd: float, n: int) -> float:
    """The MDE (a fraction) of a paired t-test over `n` >= 2 seeds at SD `sd` of the differences."""
    return _noncentrality(n) * sd / math.sqrt(n)


def seeds_for(sd: float, effect: float = TARGET_MDE) -> int:
    """The fewest seeds whose MDE at SD `sd` is at most `effect`."""
    # The MDE is above its large-n limit (z_0.975 + z_0.8) sd / sqrt(n), so no fewer seeds can do.
    z = stats.norm.ppf(0.5 + CONFIDENCE / 2) + stats.norm.ppf(POWER)
    n = max(2, math.floor((z * sd / effect) ** 2))
    while minimum_detectable_effect(sd, n) > effect:
        n += 1
    return n


def pooled_sd(differences: Iterable[PairedDifference]) -> tuple[float, int]:
    """(SD, degrees of freedom) of several paired differences' SDs pooled: sqrt(sum (n-1) s^2 / sum (n-1))."""
    differences = list(differences)
    df = sum(d.n - 1 for d in differences)
    return (math.sqrt(sum((d.n - 1) * d.sd**2 for d in differences) / df) if df else math.nan), df


@dataclass(frozen=True)
class Verdict:
    claim: Claim
    outcome: str  # one of REPRODUCED, CONTRADICTED, NO_EFFECT, NOT_RESOLVED, ONE_SEED, PENDING
    left: Mapping[int, SuccessRate]  # per training seed, the claim's metric
    right: Mapping[int, SuccessRate]
    margin: float  # δ, as a fraction
    difference: PairedDifference | None = None  # None with fewer than two seeds in common


def judge(claim: Claim, left: Mapping[int, SuccessRate], right: Mapping[int, SuccessRate], *, margin: float) -> Verdict:
    """`left`, `right`: per training seed, the claim's metric of its two conditions; `margin` δ as a fraction."""
    if not left or not right:
        return Verdict(claim, PENDING, left, right, margin)
    difference = paired_difference({s: r.sr for s, r in left.items()}, {s: r.sr for s, r in right.items()})
    result = ONE_SEED if difference is None else outcome(claim.op, difference, margin)
    return Verdict(claim, result, left, right, margin, difference)


def claim_text(claim: Claim, labels: Mapping[str, str]) -> str:
    """The ordering claimed, in the conditions' labels: "KT > pi0.5", with ", <metric>" unless Avg."""
    return f"{labels[claim.left]} {claim.op} {labels[claim.right]}{_where(claim)}"


def sentence(verdict: Verdict, labels: Mapping[str, str]) -> str:
    """One plain line: the claim, its verdict, the numbers it rests on."""
    claim = verdict.claim
    head = f'{claim_text(claim, labels)} (paper: "{claim.statement}"): **{_wording(verdict, "effect")}**'
    return _with_numbers(head, verdict, labels)


_AS_DIFFERENCE = {REPRODUCED: "higher", CONTRADICTED: "lower"}


def difference_sentence(verdict: Verdict, labels: Mapping[str, str]) -> str:
    """One plain line for a comparison (a `left > right` verdict): is left higher, lower, or neither."""
    claim = verdict.claim
    wording = _AS_DIFFERENCE.get(verdict.outcome) or _wording(verdict, "difference")
    head = f"{labels[claim.left]} against {labels[claim.right]}{_where(claim)} ({claim.statement}): **{wording}**"
    return _with_numbers(head, verdict, labels)


def _wording(verdict: Verdict, what: str) -> str:
    if verdict.outcome == NO_EFFECT:
        return f"no {what} as large as δ = {100 * verdict.margin:g} points"
    return verdict.outcome


def _where(claim: Claim) -> str:
    return "" if claim.metric == AVG else f", {claim.metric}"


def _with_numbers(head: str, verdict: Verdict, labels: Mapping[str, str]) -> str:
    claim = verdict.claim
    missing = [labels[name] for name, rates in ((claim.left, verdict.left), (claim.right, verdict.right)) if not rates]
    if missing:
        return f"{head} ({', '.join(missing)} not run yet)."
    # Pooled over the seeds both conditions ran, so that the two rates cover the same data and scenes.
    common = sorted(set(verdict.left) & set(verdict.right))
    a, b = (
        pooled(rates[s] for s in common) if common else pooled(rates.values())
        for rates in (verdict.left, verdict.right)
    )
    over = f"seed{'s' * (len(common) > 1)} {', '.join(map(str, common))}" if common else "each condition's seeds"
    trial_level = f"Pooled over {over}, trial-level precision only: {_rate(a)} vs {_rate(b)}."
    name = f"{labels[claim.left]} minus {labels[claim.right]}"
    d = verdict.difference
    if d is None:  # at most one seed in common: its difference, else the pooled one
        where = (
            f"at training seed {common[0]}, the only one in common" if common else "pooled, no training seed in common"
        )
        return f"{head}. {name}: {_points(a.sr - b.sr)} points {where}. {trial_level}"
    per_seed = ", ".join(f"{100 * verdict.left[s].sr:.1f} vs {100 * verdict.right[s].sr:.1f}" for s in d.seeds)
    return (
        f"{head}. {name}, paired over {d.n} seeds: {_points(d.mean)} points, 95 % CI [{_points(d.low)}, {_points(d.high)}]; "
        f"between-seed SD of the difference {100 * d.sd:.1f} points; MDE (80 % power) {100 * minimum_detectable_effect(d.sd, d.n):.1f} "
        f"points at {d.n} seeds, {100 * TARGET_MDE:g} points would need {seeds_for(d.sd)}. Per seed {per_seed}. {trial_level}"
    )


def _points(fraction: float) -> str:
    return f"{100 * fraction:+.1f}"


def _rate(rate: SuccessRate) -> str:
    return f"{100 * rate.sr:.1f} % [{100 * rate.ci_low:.1f}, {100 * rate.ci_high:.1f}] ({rate.successes}/{rate.trials})"
