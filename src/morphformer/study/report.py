"""`morphformer study report NAME`: the paper-style table, learning curves and verdicts of a study,
from its summary.json files; whatever has finished is reported, the rest marked partial.

A cell is `SR ± Δ`: the SR pooled over the training seeds (sum of successes / sum of trials) with
its Wilson 95 % half-width; with two or more seeds, `[lo–hi]` beside it is the range of the per-seed
SRs. The Wilson interval treats every trial as independent, so it is trial-level precision only and
leaves out seed-to-seed variation. The verdicts rest on the seeds (study/verdicts.py); the report
says how much the seeds vary and what effect the study can detect. Bold marks the best pooled SR of a
column, underline the second.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from morphformer.errors import StudyError
from morphformer.evaluate.report import LATEX_ESCAPE, condition_label, latex_table_head, learning_curves, rank_marks
from morphformer.evaluate.rollout import Condition
from morphformer.evaluate.stats import SuccessRate, macro_sr, pooled
from morphformer.files import write_atomic
from morphformer.study.definitions import AVG, Claim, Study
from morphformer.study.results import SUMMARY_FILE, Curve, read_curve, read_summary
from morphformer.study.verdicts import (
    CONTRADICTED,
    REPRODUCED,
    TARGET_MDE,
    Verdict,
    claim_text,
    difference_sentence,
    judge,
    minimum_detectable_effect,
    pooled_sd,
    seeds_for,
    sentence,
)

SeedRates = Mapping[int, Mapping[Condition, SuccessRate]]  # training seed -> per-task SR (one step)
REPORT_FILE = "report.md"
LATEX_FILE = "table.tex"


@dataclass(frozen=True)
class Cell:
    """One table cell, in %: the pooled SR, its Wilson half-width (None for Macro), and the range of
    the per-seed values (None with fewer than two seeds)."""

    sr: float
    delta: float | None
    spread: tuple[float, float] | None


def load_summaries(study: Study, out: Path) -> dict[str, dict[int, dict]]:
    """{condition: {seed: summary}} of every finished condition and seed under `out`."""
    found: dict[str, dict[int, dict]] = {}
    for condition in study.conditions:
        for path in sorted((Path(out) / condition.name).glob(f"seed_*/{SUMMARY_FILE}")):
            seed = path.parent.name.removeprefix("seed_")
            if seed.isdigit():
                found.setdefault(condition.name, {})[int(seed)] = read_summary(path)
    return found


def _columns(rows: Mapping[str, SeedRates]) -> list[Condition]:
    seen: dict[Condition, None] = {}
    for by_seed in rows.values():
        for rates in by_seed.values():
            seen.update(dict.fromkeys(rates))
    return list(seen)


def metric_rate(rates: Mapping[Condition, SuccessRate], metric: str) -> SuccessRate | None:
    """ "Avg": pooled over all tasks; an embodiment: pooled over its tasks (None if it has none)."""
    chosen = [r for (embodiment, _), r in rates.items() if metric in (AVG, embodiment)]
    return pooled(chosen) if chosen else None


def _macro(rates: Mapping[Condition, SuccessRate]) -> float | None:
    embodiments = dict.fromkeys(e for e, _ in rates)
    return macro_sr({e: metric_rate(rates, e) for e in embodiments}) if len(embodiments) > 1 else None


def metric_value(rates: Mapping[Condition, SuccessRate], metric: str) -> float:
    """A study's `paper_metric` of one step's rates: "Macro" (the mean of the embodiments' pooled SRs;
    Avg with one embodiment) or "Avg" / an embodiment (`metric_rate`)."""
    if metric == "Macro":
        macro = _macro(rates)
        if macro is not None:
            return macro
        metric = AVG
    rate = metric_rate(rates, metric)
    if rate is None:
        raise StudyError(f"no task of {metric} in these results")
    return rate.sr


def table_cells(rows: Mapping[str, SeedRates]) -> tuple[list[str], dict[str, list[Cell | None]]]:
    """Header (Avg, Macro with several embodiments, then each task) and each row's cells; a row
    without results, or a task it was not evaluated on, gets None."""
    columns = _columns(rows)
    with_macro = len({e for e, _ in columns}) > 1
    header = [AVG] + (["Macro"] if with_macro else []) + [condition_label(c) for c in columns]
    cells: dict[str, list[Cell | None]] = {}
    for name, by_seed in rows.items():
        if not by_seed:
            cells[name] = [None] * len(header)
            continue
        tasks = [c for c in columns if any(c in rates for rates in by_seed.values())]
        pooled_row = {c: pooled(rates[c] for rates in by_seed.values() if c in rates) for c in tasks}
        row = [_cell(metric_rate(pooled_row, AVG), [metric_rate(r, AVG).sr for r in by_seed.values()])]
        if with_macro:
            macro = _macro(pooled_row)
            row.append(
                None if macro is None else Cell(100 * macro, None, _spread([_macro(r) for r in by_seed.values()]))
            )
        for c in columns:
            row.append(_cell(pooled_row[c], [r[c].sr for r in by_seed.values() if c in r]) if c in pooled_row else None)
        cells[name] = row
    return header, cells


def _spread(values: Sequence[float | None]) -> tuple[float, float] | None:
    values = [100 * v for v in values if v is not None]
    return (min(values), max(values)) if len(values) >= 2 else None


def _cell(rate: SuccessRate, per_seed: Sequence[float]) -> Cell:
    return Cell(100 * rate.sr, 100 * rate.half_width, _spread(per_seed))


def _marks(header: list[str], cells: Mapping[str, list[Cell | None]]) -> dict[str, list[int]]:
    """Per row and column: 1 best pooled SR of the column, 2 second best, else 0."""
    by_column = [
        rank_marks([None if row[c] is None else row[c].sr for row in cells.values()]) for c in range(len(header))
    ]
    return {name: [by_column[c][r] for c in range(len(header))] for r, name in enumerate(cells)}


def _markdown_cell(cell: Cell | None, mark: int) -> str:
    if cell is None:
        return "–"
    value = {1: f"**{cell.sr:.1f}**", 2: f"<ins>{cell.sr:.1f}</ins>"}.get(mark, f"{cell.sr:.1f}")
    delta = "" if cell.delta is None else f" ± {cell.delta:.1f}"
    spread = "" if cell.spread is None else f" [{cell.spread[0]:.1f}–{cell.spread[1]:.1f}]"
    return value + delta + spread


def _latex_cell(cell: Cell | None, mark: int) -> str:
    if cell is None:
        return "--"
    value = {1: rf"\textbf{{{cell.sr:.1f}}}", 2: rf"\uline{{{cell.sr:.1f}}}"}.get(mark, f"{cell.sr:.1f}")
    extra = ("" if cell.delta is None else rf"\,$\pm$\,{cell.delta:.1f}") + (
        "" if cell.spread is None else rf"\,[{cell.spread[0]:.1f}--{cell.spread[1]:.1f}]"
    )
    return value + (rf"{{\footnotesize{extra}}}" if extra else "")


def markdown_table(study: Study, rows: Mapping[str, SeedRates]) -> str:
    """`| Condition | Avg | [Macro] | tasks ... | [Paper] |`, SR ± Δ in %, the rows in the study's order."""
    header, cells = table_cells(rows)
    marks = _marks(header, cells)
    paper = any(c.paper_sr is not None for c in study.conditions)
    titles = header + ([f"Paper {study.paper_metric}"] if paper else [])
    lines = ["| Condition | " + " | ".join(titles) + " |", "|---|" + "---:|" * len(titles)]
    for name, row in cells.items():
        condition = study.condition(name)
        texts = [_markdown_cell(cell, mark) for cell, mark in zip(row, marks[name], strict=True)]
        if paper:
            texts.append("–" if condition.paper_sr is None else f"{condition.paper_sr:.1f}")
        lines.append(f"| {condition.label} | " + " | ".join(texts) + " |")
    return "\n".join(lines) + "\n"


def latex_table(study: Study, rows: Mapping[str, SeedRates]) -> str:
    """A booktabs table as the paper's (needs `booktabs` and `ulem` for \\uline)."""
    header, cells = table_cells(rows)
    marks = _marks(header, cells)
    spread = "; [min--max] over the seeds" if study.seeds > 1 else ""
    caption = (
        f"{study.title.translate(LATEX_ESCAPE)}. Success rate (SR\\%) pooled over training seeds, Wilson 95\\% CI "
        f"half-width (trial-level precision only, without seed-to-seed variation){spread}."
    )
    lines = latex_table_head(caption, "Condition", header)
    for name, row in cells.items():
        label = study.condition(name).label.translate(LATEX_ESCAPE).replace("pi0.5", r"$\pi_{0.5}$")
        lines.append(
            label + " & " + " & ".join(_latex_cell(c, m) for c, m in zip(row, marks[name], strict=True)) + r" \\"
        )
    lines += [r"\bottomrule", r"\end{tabular}", rf"\label{{tab:study_{study.name}}}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def final_rates(
    summaries: Mapping[str, Mapping[int, dict]], study: Study
) -> dict[str, dict[int, dict[Condition, SuccessRate]]]:
    """Per condition (all of the study's, in its order) and seed, the last evaluated step's SRs."""
    return {
        c.name: {seed: read_curve(s)[-1][1] for seed, s in sorted(summaries.get(c.name, {}).items())}
        for c in study.conditions
    }


def verdicts(study: Study, rows: Mapping[str, SeedRates], claims: Sequence[Claim] | None = None) -> list[Verdict]:
    """A verdict per claim (default: the study's claims) from the per-seed final rates."""

    def by_seed(name: str, metric: str) -> dict[int, SuccessRate]:
        rates = {seed: metric_rate(r, metric) for seed, r in rows.get(name, {}).items()}
        return {seed: rate for seed, rate in rates.items() if rate is not None}

    margin = study.equivalence_margin / 100
    return [
        judge(claim, by_seed(claim.left, claim.metric), by_seed(claim.right, claim.metric), margin=margin)
        for claim in (study.claims if claims is None else claims)
    ]


def seed_variation(study: Study, rows: Mapping[str, SeedRates], judged: Sequence[Verdict]) -> list[str]:
    """How much the training seeds vary: the reference's Avg SR against its binomial spread, the
    paired differences' pooled SD, and the MDE it gives at the study's seeds."""
    reference = [metric_rate(rates, AVG) for rates in rows.get(study.reference.name, {}).values()]
    if len(reference) < 2:
        return [
            f"{study.reference.label} has {len(reference)} training seed(s): the seed-to-seed variation is not "
            "measured, so no claim gets a verdict (point estimates and trial-level intervals only)."
        ]
    p, trials = pooled(reference).sr, np.mean([r.trials for r in reference])
    lines = [
        f"Between-seed SD of {study.reference.label}'s Avg SR over its {len(reference)} seeds: "
        f"{100 * np.std([r.sr for r in reference], ddof=1):.1f} points; the binomial SD of one seed's Avg at "
        f"{trials:g} trials would be at most {100 * math.sqrt(p * (1 - p) / trials):.1f}."
    ]
    unique = {(frozenset((v.claim.left, v.claim.right)), v.claim.metric): v.difference for v in judged if v.difference}
    sd, df = pooled_sd(unique.values())
    if df:
        # The design's seeds (more where more ran): what the study detects once every claim has them all.
        n = max(study.seeds, *(d.n for d in unique.values()))
        lines.append(
            f"Pooled SD of the {len(unique)} paired differences: {100 * sd:.1f} points (df {df}). At that SD a "
            f"two-sided 5 % paired t-test over {n} seeds has 80 % power for effects of "
            f"{100 * minimum_detectable_effect(sd, n):.1f} points and more (MDE, noncentral t); "
            f"{100 * TARGET_MDE:g} points would need {seeds_for(sd)} seeds."
        )
    return lines


def chance_resolutions(judged: Sequence[Verdict], labels: Mapping[str, str]) -> list[str]:
    """How many of the directional claims (`>`, `<`) chance alone would reproduce or contradict at 5 %
    each, and the Benjamini-Hochberg q (over those claims) of each one that is: one verdict among many
    is weak evidence."""
    # A claim listed under two statements (e.g. "FiLM adds" and "best") is one test.
    unique = {(v.claim.left, v.claim.op, v.claim.right, v.claim.metric): v for v in judged}
    tested = [v for v in unique.values() if v.difference and v.claim.op in (">", "<")]
    if not tested:
        return []
    q = stats.false_discovery_control([v.difference.p_value for v in tested])
    resolved = [
        f"{claim_text(v.claim, labels)} {v.outcome} (p = {v.difference.p_value:.2g}, q = {qv:.2g})"
        for v, qv in zip(tested, q, strict=True)
        if v.outcome in (REPRODUCED, CONTRADICTED)
    ]
    return [
        f"Each verdict is its own 5 % test. Of the {len(tested)} claim(s) of a direction with two seeds or more, "
        f"chance alone would reproduce or contradict about {0.05 * len(tested):.1f} if no condition differed. "
        + (
            "Reproduced or contradicted, with the Benjamini-Hochberg q over those claims: " + "; ".join(resolved) + "."
            if resolved
            else "None is reproduced or contradicted."
        )
    ]


def pooled_curve(curves: Sequence[Curve]) -> Curve:
    """One curve from the seeds' curves: at each step, each task pooled over the seeds that have it."""
    steps = sorted({step for curve in curves for step, _ in curve})
    points = []
    for step in steps:
        rows = [rates for curve in curves for s, rates in curve if s == step]
        tasks = dict.fromkeys(c for rates in rows for c in rates)
        points.append((step, {c: pooled(r[c] for r in rows if c in r) for c in tasks}))
    return points


def write_curves(study: Study, summaries: Mapping[str, Mapping[int, dict]], out: Path) -> list[Path]:
    """Per embodiment, SR vs step of every condition evaluated on it (so a mixture's curve and the
    single-robot run's share a panel); and Macro for the conditions with several embodiments."""
    curves = {
        c.label: pooled_curve([read_curve(s) for s in summaries[c.name].values()])
        for c in study.conditions
        if c.name in summaries
    }
    embodiments = list(dict.fromkeys(e for curve in curves.values() for _, rates in curve for e, _ in rates))
    paths = []
    for embodiment in embodiments:
        panel = {}
        for label, curve in curves.items():
            own = [(step, {c: r for c, r in rates.items() if c[0] == embodiment}) for step, rates in curve]
            if any(rates for _, rates in own):
                panel[label] = own
        paths.append(learning_curves(panel, Path(out) / f"curves_{embodiment}.png"))
    several = {label: curve for label, curve in curves.items() if len({e for _, rates in curve for e, _ in rates}) > 1}
    if several:
        paths.append(learning_curves(several, Path(out) / "curves_macro.png"))
    return paths


def _partial(study: Study, summaries: Mapping[str, Mapping[int, dict]]) -> list[str]:
    """What is missing: conditions not run, seeds not finished, fewer trials than the budget's."""
    notes = []
    for condition in study.conditions:
        seeds = summaries.get(condition.name, {})
        if not seeds:
            notes.append(f"{condition.label}: not run yet")
            continue
        if len(seeds) < study.seeds:
            notes.append(f"{condition.label}: {len(seeds)} of {study.seeds} training seeds")
        short = sorted({s["trials"] for s in seeds.values() if s["trials"] < study.budget.trials})
        if short:
            notes.append(
                f"{condition.label}: {', '.join(map(str, short))} trials per task, not the budget's {study.budget.trials}"
            )
        if condition != study.reference and _uncalibrated_seeds(study, seeds):
            notes.append(f"{condition.label}: run before the budget was calibrated (--allow-uncalibrated)")
    return notes


def _uncalibrated_seeds(study: Study, seeds: Mapping[int, dict]) -> list[int]:
    """Seeds made before the study's (now calibrated) budget was marked calibrated."""
    return sorted(k for k, s in seeds.items() if not s.get("budget_calibrated")) if study.budget.calibrated else []


def _calibration_note(study: Study, summaries: Mapping[str, Mapping[int, dict]]) -> list[str]:
    """The reference's seeds that chose the budget: made before it was marked, part of the study all the same."""
    made_before = _uncalibrated_seeds(study, summaries.get(study.reference.name, {}))
    if not made_before:
        return []
    which = ", ".join(map(str, made_before))
    return [
        f"{study.reference.label}, seed {which}: the calibration run that chose this budget (on it alone), kept as its result.",
        "",
    ]


def _machine_note(study: Study, summaries: Mapping[str, Mapping[int, dict]]) -> list[str]:
    """Where the runs were made: the same config scores differently on another CPU, so a table whose
    rows come from several machines says which row ran where."""
    where: dict[str, list[str]] = {}
    labels = {c.name: c.label for c in study.conditions}
    for name, seeds in summaries.items():
        for seed, summary in sorted(seeds.items()):
            made = summary.get("machine")
            key = (
                f"{made['cpu']} ({made['cores']} cores; torch {made['torch']}, MuJoCo {made['mujoco']})"
                if made
                else "a machine not recorded (run before results recorded it)"
            )
            where.setdefault(key, []).append(f"{labels.get(name, name)} seed {seed}")
    if len(where) == 1:
        return [f"Run on {next(iter(where))}.", ""]
    return [
        "Run on several machines, whose results are not comparable trial for trial:",
        "",
        *(f"- {key}: {', '.join(runs)}" for key, runs in where.items()),
        "",
    ]


def report_markdown(study: Study, summaries: Mapping[str, Mapping[int, dict]], curve_files: Sequence[Path]) -> str:
    rows = final_rates(summaries, study)
    budget = study.budget
    status = (
        "calibrated"
        if budget.calibrated
        else "**uncalibrated** (not a comparison: the benchmark's regime is not frozen)"
    )
    partial = _partial(study, summaries)
    lines = [
        f"# Study `{study.name}`: {study.title}" + (" (partial)" if partial else ""),
        "",
        f"Budget ({status}): {budget.demos} demonstrations per task, {budget.train_steps} training steps, "
        f"{budget.trials} trials per task, {study.seeds} training seed(s). {budget.note}".rstrip(),
        "",
        "SR % pooled over training seeds ± the Wilson 95 % half-width (trial-level precision only: it treats "
        "every trial as independent and leaves out seed-to-seed variation)"
        + ("; [min–max] of the per-seed SRs" if study.seeds > 1 else "")
        + "; **bold** best, <ins>underline</ins> second.",
        "",
        markdown_table(study, rows),
        *_calibration_note(study, summaries),
        *_machine_note(study, summaries),
    ]
    if partial:
        lines += ["Partial:", "", *(f"- {note}" for note in partial), ""]
    labels = {c.name: c.label for c in study.conditions}
    claimed = verdicts(study, rows)
    differences = verdicts(study, rows, [c.as_claim() for c in study.comparisons])
    lines += [
        "## Between training seeds",
        "",
        f"The training seed is the unit of replication. Each verdict pairs the two conditions seed by seed "
        f"(a seed index gives both the same data and evaluation scenes) and rests on the mean per-seed "
        f"difference with its 95 % Student t-interval over the seeds; δ = {study.equivalence_margin:g} points "
        '(docs/design/study.md, "Verdict rule").',
        "",
        *(
            line
            for paragraph in (
                *seed_variation(study, rows, [*claimed, *differences]),
                *chance_resolutions(claimed, labels),
            )
            for line in (paragraph, "")
        ),
    ]
    if study.claims:
        lines += ["## Verdicts", "", *(f"- {sentence(v, labels)}" for v in claimed), ""]
    else:
        lines += ["No ordering is claimed for this study: the table is the result.", ""]
    if study.comparisons:
        lines += [
            "## Measured beyond the paper",
            "",
            *(f"- {difference_sentence(v, labels)}" for v in differences),
            "",
        ]
    if curve_files:
        lines += ["## Learning curves", "", *(f"![{path.stem}]({path.name})" for path in curve_files), ""]
    return "\n".join(lines)


def write_report(study: Study, out: Path) -> Path:
    """report.md, table.tex, (for studies with learning curves) curves_*.png and (with rows trained on a
    number of demonstrations) sr_vs_demos.png into `out`."""
    summaries = load_summaries(study, out)
    if not summaries:
        raise StudyError(
            f"{out}: no finished run of study {study.name} (no */seed_*/summary.json); run `morphformer study run {study.name}` first"
        )
    curve_files = write_curves(study, summaries, out) if study.budget.curve_points > 1 else []
    write_atomic(Path(out) / LATEX_FILE, latex_table(study, final_rates(summaries, study)))
    path = Path(out) / REPORT_FILE
    from morphformer.study.lesions import report_section  # the lesion tables of the conditions that have them
    from morphformer.study.report_transfer import transfer_section  # rows trained on a number of demos

    text = report_markdown(study, summaries, curve_files) + transfer_section(study, out) + report_section(study, out)
    write_atomic(path, text)
    return path
