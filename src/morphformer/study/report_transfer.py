"""The transfer section of a study whose rows train on a number of demonstrations (`Condition.demos`,
the `unseen_robot` study; docs/design/study.md, "The unseen-robot study"), from each row's trials.csv:

- `sr_vs_demos.png`: SR against demonstrations per family (a variant from one start: the base, scratch,
  or the base on training arms), one panel pooled over the generated arms, one per named robot, with the
  95 % t-interval over training seeds as error bars;
- the zero-shot table: each 0-demonstration row's SR with its Wilson interval (trial-level), and the
  seed-level paired difference of each comparison between two such rows;
- data efficiency: the demonstrations each family needs to reach the from-scratch baseline's SR at its
  most demonstrations, on the generated arms, by linear interpolation between the measured points.

A family's point at n demonstrations is the mean over seeds of each seed's SR pooled over the panel's tasks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from morphformer.embodiment.generate import GENERATED_PREFIX
from morphformer.evaluate.report import _pyplot
from morphformer.evaluate.stats import CONFIDENCE, SuccessRate, pooled, success_rate
from morphformer.study.definitions import Condition, Study
from morphformer.study.results import TRIALS_FILE, read_trials
from morphformer.study.verdicts import paired_difference

GENERATED = "generated arms"  # the panel pooled over every generated arm a row is evaluated on
PLOT_FILE = "sr_vs_demos.png"
Panel = str
Outcomes = Mapping[str, Mapping[int, list[tuple[str, bool]]]]  # row -> seed -> (embodiment, success), final step


@dataclass(frozen=True)
class Point:
    """A family at `demos` demonstrations on one panel: each training seed's pooled SR."""

    demos: int
    per_seed: Mapping[int, SuccessRate]

    @property
    def mean(self) -> float:
        return float(np.mean([r.sr for r in self.per_seed.values()]))

    @property
    def half_width(self) -> float | None:
        """The 95 % Student t half-width of the mean over seeds (None with one seed)."""
        values = [r.sr for r in self.per_seed.values()]
        if len(values) < 2:
            return None
        return float(
            stats.t.ppf(0.5 + CONFIDENCE / 2, len(values) - 1) * np.std(values, ddof=1) / math.sqrt(len(values))
        )


def families(study: Study) -> dict[str, list[Condition]]:
    """The rows with `demos`, by family (the name without its trailing `_<demos>`), each by demos."""
    found: dict[str, list[Condition]] = {}
    for c in study.conditions:
        if c.demos is not None:
            found.setdefault(c.name.removesuffix(f"_{c.demos}"), []).append(c)
    return {name: sorted(rows, key=lambda c: c.demos) for name, rows in found.items()}


def family_label(rows: Sequence[Condition]) -> str:
    """The rows' label before its demonstrations ("pi0.5, from the base, 10 demos" -> "pi0.5, from the base")."""
    return ", ".join(rows[0].label.split(", ")[:2])


def in_panel(embodiment: str, panel: Panel) -> bool:
    return embodiment.startswith(GENERATED_PREFIX + "_") if panel == GENERATED else embodiment == panel


def read_outcomes(study: Study, out: Path) -> Outcomes:
    """Each `demos` row's trials at its final evaluated step, per training seed with a trials.csv."""
    from morphformer.study.runner import evaluated_steps

    outcomes: dict[str, dict[int, list[tuple[str, bool]]]] = {}
    for rows in families(study).values():
        for c in rows:
            final = evaluated_steps(study, c)[-1]
            for path in sorted((Path(out) / c.name).glob(f"seed_*/{TRIALS_FILE}")):
                seed = path.parent.name.removeprefix("seed_")
                trials = [(e, t.success) for (step, e, _, _), t in read_trials(path).items() if step == final]
                if seed.isdigit() and trials:
                    outcomes.setdefault(c.name, {})[int(seed)] = trials
    return outcomes


def panels(outcomes: Outcomes) -> list[Panel]:
    """GENERATED, then each robot that is no generated arm, by name."""
    robots = {e for by_seed in outcomes.values() for trials in by_seed.values() for e, _ in trials}
    return [GENERATED, *sorted(e for e in robots if not in_panel(e, GENERATED))]


def seed_rates(outcomes: Outcomes, condition: str, panel: Panel) -> dict[int, SuccessRate]:
    """Per training seed, the row's trials on the panel's tasks, pooled."""
    rates = {}
    for seed, trials in outcomes.get(condition, {}).items():
        successes = [ok for e, ok in trials if in_panel(e, panel)]
        if successes:
            rates[seed] = success_rate(successes)
    return rates


def curve(outcomes: Outcomes, rows: Sequence[Condition], panel: Panel) -> list[Point]:
    points = [Point(c.demos, seed_rates(outcomes, c.name, panel)) for c in rows]
    return [p for p in points if p.per_seed]


def demos_to_reach(points: Sequence[tuple[int, float]], target: float) -> float | None:
    """The fewest demonstrations at which SR reaches `target`, linear between measured (demos, SR)
    points (ascending demos); None if no point reaches it."""
    previous = None
    for demos, sr in points:
        if sr >= target:
            if previous is None:
                return float(demos)
            (d0, s0) = previous
            return d0 + (target - s0) * (demos - d0) / (sr - s0)
        previous = (demos, sr)
    return None


def write_plot(study: Study, outcomes: Outcomes, out: Path) -> Path:
    """sr_vs_demos.png: one panel per `panels`, one line per family (its colour the same in every panel,
    dashed from scratch) with seed-level error bars; the legend below the panels."""
    plt = _pyplot()
    shown = panels(outcomes)
    fig, axes = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 4.6), squeeze=False)
    for ax, panel in zip(axes[0], shown, strict=True):
        for colour, rows in enumerate(families(study).values()):
            points = curve(outcomes, rows, panel)
            if points:
                ax.errorbar(
                    [p.demos for p in points],
                    [100 * p.mean for p in points],
                    yerr=[100 * (p.half_width or 0) for p in points],
                    color=f"C{colour}",
                    linestyle="--" if rows[0].from_scratch else "-",
                    marker="o",
                    capsize=3,
                    label=family_label(rows),
                )
        ax.set_title(f"{panel} (pooled)" if panel == GENERATED else panel)
        ax.set_xlabel("demonstrations per task")
        ax.set_ylabel("SR (%)")
        ax.set_ylim(0, 100)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize="small")
    fig.tight_layout(rect=(0, 0.22, 1, 1))
    path = Path(out) / PLOT_FILE
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _rate_cell(per_seed: Mapping[int, SuccessRate]) -> str:
    if not per_seed:
        return "–"
    rate = pooled(per_seed.values())
    return f"{100 * rate.sr:.1f} ± {100 * rate.half_width:.1f}"


def zero_shot_lines(study: Study, outcomes: Outcomes) -> list[str]:
    """The 0-demonstration rows' SR (Wilson, trial-level), then each comparison between two of them (seed level)."""
    shown = panels(outcomes)
    zero = {c.name: c for c in study.conditions if c.evaluate_only}
    head = ["| Zero-shot | " + " | ".join(shown) + " |", "|---|" + "---:|" * len(shown)]
    lines = [
        "## Zero-shot",
        "",
        "SR % pooled over seeds ± the Wilson 95 % half-width (trial-level precision only).",
        "",
        *head,
        *(
            f"| {c.label} | " + " | ".join(_rate_cell(seed_rates(outcomes, n, p)) for p in shown) + " |"
            for n, c in zero.items()
        ),
        "",
    ]
    pairs = [c for c in study.comparisons if c.left in zero and c.right in zero]
    if pairs:
        lines += [
            "Paired difference in points, mean over training seeds [95 % t-interval] (seed level):",
            "",
            "| Difference | " + " | ".join(shown) + " |",
            "|---|" + "---:|" * len(shown),
        ]
        for pair in pairs:
            cells = []
            for panel in shown:
                left, right = (seed_rates(outcomes, name, panel) for name in (pair.left, pair.right))
                d = paired_difference({k: r.sr for k, r in left.items()}, {k: r.sr for k, r in right.items()})
                if d is not None:
                    cells.append(f"{100 * d.mean:+.1f} [{100 * d.low:+.1f}, {100 * d.high:+.1f}]")
                else:
                    cells.append("one seed: no interval" if left and right else "–")
            lines.append(f"| {zero[pair.left].label} - {zero[pair.right].label} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def efficiency_lines(study: Study, outcomes: Outcomes) -> list[str]:
    """How many demonstrations each family needs, on the generated arms, to reach the from-scratch
    baseline's SR at its most demonstrations."""
    found = families(study)
    scratch = [rows for rows in found.values() if rows[0].from_scratch and rows[0].preset.endswith("/baseline")]
    target_points = curve(outcomes, scratch[0], GENERATED) if scratch else []
    if not target_points:
        return []
    target = target_points[-1]
    lines = [
        "## Data efficiency",
        "",
        f"Demonstrations per task each family needs to reach the SR of {family_label(scratch[0])} with "
        f"{target.demos} demonstrations on the held-out generated arms ({100 * target.mean:.1f} %, mean over "
        f"{len(target.per_seed)} seed(s)): linear between the measured points of the seed means; "
        f"> {target.demos} where no point reaches it.",
        "",
        "| Family | demonstrations | measured (demos: SR %) |",
        "|---|---:|---|",
    ]
    for rows in found.values():
        points = curve(outcomes, rows, GENERATED)
        if len(points) < 2:
            continue
        needed = demos_to_reach([(p.demos, p.mean) for p in points], target.mean)
        text = f"> {points[-1].demos}" if needed is None else f"{needed:.1f}"
        measured = ", ".join(f"{p.demos}: {100 * p.mean:.1f}" for p in points)
        lines.append(f"| {family_label(rows)} | {text} | {measured} |")
    return [*lines, ""]


def transfer_section(study: Study, out: Path) -> str:
    """The plot, the zero-shot table and the data efficiency, as Markdown ("" for a study without `demos` rows)."""
    outcomes = read_outcomes(study, out)
    if not outcomes:
        return ""
    plot = write_plot(study, outcomes, out)
    return "\n".join(
        [
            "## SR against demonstrations",
            "",
            "Each point: the mean over training seeds of each seed's SR pooled over the panel's tasks; error bars: "
            "the 95 % t-interval over seeds (none with one seed).",
            "",
            f"![{plot.stem}]({plot.name})",
            "",
            *zero_shot_lines(study, outcomes),
            *efficiency_lines(study, outcomes),
        ]
    )
