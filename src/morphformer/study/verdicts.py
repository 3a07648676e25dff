"""A verdict per claimed ordering, from the Wilson 95 % intervals and the training seeds.

For `a > b` (`a < b` is `b > a`), with a and b pooled over seeds and the claim's tasks:
- reproduced: a's interval lies wholly above b's;
- contradicted: a's interval lies wholly below b's;
- not resolved: the intervals overlap.
`a >= b` reads "a no worse than b": contradicted when a's interval lies wholly below b's,
reproduced when a's SR is at least b's otherwise, not resolved when it is lower within the noise.
With two or more training seeds, a strict ordering whose per-seed SRs point both ways (a above b
for one seed, below for another) is not reproduced, whatever the pooled intervals say: a small
model trained from scratch varies between seeds, and pooling would hide it. `>=` is exempt: seeds
that disagree are what "comparable" predicts, so it is judged on the pooled SRs alone.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from morphformer.evaluate.stats import SuccessRate, pooled
from morphformer.study.definitions import AVG, Claim

REPRODUCED = "reproduced"
CONTRADICTED = "contradicted"
NOT_RESOLVED = "not resolved"
FLIPS = "not reproduced"  # the ordering flips between training seeds
PENDING = "no results yet"
_SWAPPED = {"<": ">", "<=": ">="}


@dataclass(frozen=True)
class Verdict:
    claim: Claim
    outcome: str  # one of REPRODUCED, CONTRADICTED, NOT_RESOLVED, FLIPS, PENDING
    left: SuccessRate | None  # pooled over the seeds
    right: SuccessRate | None
    per_seed: tuple[tuple[int, float, float], ...] = ()  # (seed, left SR, right SR) on the seeds both sides have

    @property
    def flips(self) -> bool:
        return self.outcome == FLIPS


def judge(claim: Claim, left: Mapping[int, SuccessRate], right: Mapping[int, SuccessRate]) -> Verdict:
    """`left`, `right`: per training seed, the claim's metric of its two conditions."""
    if not left or not right:
        return Verdict(
            claim, PENDING, pooled(left.values()) if left else None, pooled(right.values()) if right else None
        )
    a, b = pooled(left.values()), pooled(right.values())
    per_seed = tuple((seed, left[seed].sr, right[seed].sr) for seed in sorted(set(left) & set(right)))
    return Verdict(claim, _outcome(claim.op, a, b, per_seed), a, b, per_seed)


def _outcome(op: str, a: SuccessRate, b: SuccessRate, per_seed: tuple[tuple[int, float, float], ...]) -> str:
    if op in _SWAPPED:
        op, a, b = _SWAPPED[op], b, a
        per_seed = tuple((seed, right, left) for seed, left, right in per_seed)
    differences = [left - right for _, left, right in per_seed]
    if op == ">" and len(differences) >= 2 and min(differences) < 0 < max(differences):
        return FLIPS
    if a.ci_high < b.ci_low:
        return CONTRADICTED
    if op == ">":
        return REPRODUCED if a.ci_low > b.ci_high else NOT_RESOLVED
    return REPRODUCED if a.sr >= b.sr else NOT_RESOLVED


def sentence(verdict: Verdict, labels: Mapping[str, str]) -> str:
    """One plain line: the claim, its verdict, the numbers it rests on."""
    claim = verdict.claim
    head = f'{labels[claim.left]} {claim.op} {labels[claim.right]}{_where(claim)} (paper: "{claim.statement}"): **{verdict.outcome}**'
    if verdict.outcome == FLIPS:
        head += ", the ordering flips between training seeds"
    elif verdict.outcome == NOT_RESOLVED:
        head += (
            ", the 95 % intervals overlap"
            if _overlap(verdict)
            else ", the SR is on the claim's wrong side within the noise"
        )
    return _with_numbers(head, verdict, labels)


_DIFFERENCES = {
    REPRODUCED: "higher",
    CONTRADICTED: "lower",
    NOT_RESOLVED: "not resolved, the 95 % intervals overlap",
    FLIPS: "not resolved, the difference flips between training seeds",
    PENDING: PENDING,
}


def difference_sentence(verdict: Verdict, labels: Mapping[str, str]) -> str:
    """One plain line for a comparison (a `left > right` verdict): is left higher, lower, or neither."""
    claim = verdict.claim
    head = f"{labels[claim.left]} against {labels[claim.right]}{_where(claim)} ({claim.statement}): **{_DIFFERENCES[verdict.outcome]}**"
    return _with_numbers(head, verdict, labels)


def _where(claim: Claim) -> str:
    return "" if claim.metric == AVG else f", {claim.metric}"


def _with_numbers(head: str, verdict: Verdict, labels: Mapping[str, str]) -> str:
    claim = verdict.claim
    if verdict.left is None or verdict.right is None:
        missing = [labels[n] for n, r in ((claim.left, verdict.left), (claim.right, verdict.right)) if r is None]
        return f"{head} ({', '.join(missing)} not run yet)."
    numbers = f"{_rate(verdict.left)} vs {_rate(verdict.right)}"
    if len(verdict.per_seed) >= 2:
        numbers += "; per seed " + ", ".join(
            f"{100 * left:.1f} vs {100 * right:.1f}" for _, left, right in verdict.per_seed
        )
    return f"{head}. {numbers}."


def _overlap(verdict: Verdict) -> bool:
    a, b = verdict.left, verdict.right
    return a.ci_low <= b.ci_high and b.ci_low <= a.ci_high


def _rate(rate: SuccessRate) -> str:
    return f"{100 * rate.sr:.1f} % [{100 * rate.ci_low:.1f}, {100 * rate.ci_high:.1f}] ({rate.successes}/{rate.trials})"
