"""Paper-style tables (`SR ± Δ` per task and the average; Markdown and LaTeX), a progress table
(how far the trials got: lifted / closest approach) and plots (bar chart with Wilson intervals;
learning curves of SR vs training step).

A results table maps variant name -> {(embodiment, task): SuccessRate}; rows keep the mapping's
order, columns are the conditions in first-seen order. "Avg" pools every condition of the row;
"Macro" (only with several embodiments) is the mean of the per-embodiment pooled SRs. Rows of
different task sets get their averages marked † (and unranked) with a note under the table.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from morphformer.evaluate.rollout import LIFT_HEIGHT, TaskResult
from morphformer.evaluate.stats import SuccessRate, macro_sr, pooled
from morphformer.model.configuration import MORPHOLOGY_VARIANTS

Condition = tuple[str, str]  # (embodiment, task)
ResultTable = Mapping[str, Mapping[Condition, SuccessRate]]
LearningCurve = Sequence[tuple[int, Mapping[Condition, SuccessRate]]]  # (training step, results)

_MASK_LABELS = {"full": "Full-Mask", "mix": "Mix-Mask", "soft": "Soft-Mask"}


def variant_label(name: str) -> str:
    """Paper row label of a model variant: `pi0.5` for the baseline, else `KT + Mix-Mask + FiLM`."""
    morphology = MORPHOLOGY_VARIANTS.get(name)
    if morphology is None:
        return name
    if not morphology.kinematic_tokens:
        return "pi0.5"
    parts = ["KT"]
    if morphology.topology != "none":
        parts.append(_MASK_LABELS.get(morphology.topology, f"Adj-Mask ({morphology.topology})"))
    if morphology.film:
        parts.append("FiLM")
    if morphology.aux_tokens:
        parts.append(f"AKT (M={morphology.aux_tokens})")
    return " + ".join(parts)


def condition_label(condition: Condition) -> str:
    embodiment, task = condition
    return f"{embodiment}/{task}"


def _conditions(results: ResultTable) -> list[Condition]:
    seen: dict[Condition, None] = {}
    for row in results.values():
        seen.update(dict.fromkeys(row))
    return list(seen)


def _embodiments(conditions: Sequence[Condition]) -> list[str]:
    return list(dict.fromkeys(embodiment for embodiment, _ in conditions))


def summary_columns(row: Mapping[Condition, SuccessRate]) -> dict[str, SuccessRate | float]:
    """ "Avg" (pooled SuccessRate) and, with several embodiments, "Macro" (a float)."""
    columns: dict[str, SuccessRate | float] = {"Avg": pooled(row.values())}
    per_embodiment = {
        embodiment: pooled(rate for (emb, _), rate in row.items() if emb == embodiment)
        for embodiment in _embodiments(list(row))
    }
    if len(per_embodiment) > 1:
        columns["Macro"] = macro_sr(per_embodiment)
    return columns


def rank_marks(values: Sequence[float | None]) -> list[int]:
    """1 for the best value of a column, 2 for the second best (ties share a rank), else 0."""
    distinct = sorted({round(v, 6) for v in values if v is not None}, reverse=True)
    ranks = {v: i + 1 for i, v in enumerate(distinct[:2])} if len(distinct) > 1 else {}
    return [ranks.get(round(v, 6), 0) if v is not None else 0 for v in values]


def _table_cells(results: ResultTable) -> tuple[list[str], list[list[tuple[float | None, float | None]]]]:
    """Header labels and, per row, (SR %, Δ %) cells; None where a condition was not evaluated."""
    conditions = _conditions(results)
    has_macro = len(_embodiments(conditions)) > 1
    header = ["Avg"] + (["Macro"] if has_macro else []) + [condition_label(c) for c in conditions]
    rows = []
    for row in results.values():
        summary = summary_columns(row)
        avg = summary["Avg"]
        cells = [(100 * avg.sr, 100 * avg.half_width)]
        if has_macro:
            cells.append((100 * summary["Macro"], None) if "Macro" in summary else (None, None))
        for condition in conditions:
            rate = row.get(condition)
            cells.append((100 * rate.sr, 100 * rate.half_width) if rate else (None, None))
        rows.append(cells)
    return header, rows


def mixed_task_sets(results: ResultTable) -> bool:
    """True when the rows scored different sets of (embodiment, task): their Avg/Macro then average different tasks."""
    return len({frozenset(row) for row in results.values()}) > 1


def markdown_table(results: ResultTable) -> str:
    """`| Variant | Avg | [Macro] | emb/task ... |` with `SR ± Δ` in percent; best SR per column bold.

    Rows of different task sets: their Avg and Macro are marked † and not ranked, and a note under
    the table says over how many tasks each row's Avg is (the per-task columns stay comparable)."""
    header, rows = _table_cells(results)
    mixed = mixed_task_sets(results)
    summaries = header.index(condition_label(_conditions(results)[0])) if mixed else 0  # the Avg/Macro columns
    marks = [rank_marks([row[c][0] for row in rows]) if c >= summaries else [0] * len(rows) for c in range(len(header))]
    lines = [
        "| Variant | " + " | ".join(header) + " |",
        "|---|" + "---:|" * len(header),
    ]
    for r, (name, cells) in enumerate(zip(results, rows, strict=True)):
        texts = []
        for c, (sr, delta) in enumerate(cells):
            if sr is None:
                texts.append("–")
                continue
            value = f"**{sr:.1f}**" if marks[c][r] == 1 else f"{sr:.1f}"
            texts.append((value if delta is None else f"{value} ± {delta:.1f}") + ("†" if c < summaries else ""))
        lines.append(f"| {variant_label(name)} | " + " | ".join(texts) + " |")
    if mixed:
        counts = ", ".join(f"{variant_label(name)} {len(row)}" for name, row in results.items())
        lines += [
            "",
            f"† The rows scored different task sets, so their Avg/Macro average different tasks (tasks per row: "
            f"{counts}; – = not evaluated): compare the per-task columns, not the averages.",
        ]
    return "\n".join(lines) + "\n"


def progress_table(results: Mapping[str, Mapping[Condition, TaskResult]]) -> str:
    """Markdown: per variant and condition, the share of trials that lifted the object (± Δ, %)
    and the median closest approach of the object to the target beside its median distance at
    the start (cm). Where SR is 0 for every variant, this still tells them apart (and says
    whether they grasp or move the object at all)."""
    conditions = _conditions(results)
    lines = [
        f"Lifted >= {100 * LIFT_HEIGHT:.0f} cm (% of trials ± Δ); the object's closest approach to the target, of its "
        "distance at the start (medians, cm):",
        "",
        "| Variant | " + " | ".join(condition_label(c) for c in conditions) + " |",
        "|---|" + "---:|" * len(conditions),
    ]
    for name, row in results.items():
        cells = []
        for condition in conditions:
            reached = None if condition not in row else row[condition].progress()
            if reached is None:
                cells.append("–")
            else:
                lifted, closest, start = reached
                cells.append(
                    f"{100 * lifted.sr:.0f} ± {100 * lifted.half_width:.0f}; {100 * closest:.1f} of {100 * start:.1f} cm"
                )
        lines.append(f"| {variant_label(name)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def success_rates(results: Mapping[str, Mapping[Condition, TaskResult]]) -> ResultTable:
    """Per-variant TaskResults -> the SR table's rows."""
    return {variant: {c: r.rate for c, r in row.items()} for variant, row in results.items()}


def report_markdown(results: Mapping[str, Mapping[Condition, TaskResult]]) -> str:
    """`table.md` of an evaluation: the SR table, then the progress table."""
    return markdown_table(success_rates(results)) + "\n" + progress_table(results)


LATEX_ESCAPE = str.maketrans({"_": r"\_", "%": r"\%", "&": r"\&"})


def latex_table_head(caption: str, first_column: str, header: Sequence[str]) -> list[str]:
    """The paper-style booktabs table's opening lines, up to \\midrule: caption, column spec, the
    "Success Rate" super-header over the `header` columns (escaped here)."""
    return [
        r"\begin{table}[t]",
        r"\centering",
        rf"\caption{{{caption}}}",
        r"\begin{tabular}{l " + "r " * len(header) + "}",
        r"\toprule",
        first_column + r" & \multicolumn{" + str(len(header)) + r"}{c}{Success Rate (SR\%) $\uparrow$ (95\% CI)} \\",
        r"\cmidrule(lr){2-" + str(len(header) + 1) + "}",
        " & " + " & ".join(h.translate(LATEX_ESCAPE) for h in header) + r" \\",
        r"\midrule",
    ]


def latex_table(
    results: ResultTable, caption: str = "Success rate (SR\\%) with the Wilson 95\\% CI half-width."
) -> str:
    """A booktabs table like the paper's (needs `booktabs` and `ulem` for \\uline)."""
    header, rows = _table_cells(results)
    marks = [rank_marks([row[c][0] for row in rows]) for c in range(len(header))]
    lines = latex_table_head(caption, "Variant", header)
    for r, (name, cells) in enumerate(zip(results, rows, strict=True)):
        texts = []
        for c, (sr, delta) in enumerate(cells):
            if sr is None:
                texts.append("--")
                continue
            value = {1: rf"\textbf{{{sr:.1f}}}", 2: rf"\uline{{{sr:.1f}}}"}.get(marks[c][r], f"{sr:.1f}")
            texts.append(value if delta is None else rf"{value}{{\footnotesize\,$\pm$\,{delta:.1f}}}")
        label = variant_label(name).translate(LATEX_ESCAPE).replace("pi0.5", r"$\pi_{0.5}$")
        lines.append(label + " & " + " & ".join(texts) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only; never needs a display
    import matplotlib.pyplot as plt

    return plt


def bar_chart(results: ResultTable, path: str | Path) -> Path:
    """Grouped bars: one group per condition (and "Avg"), one bar per variant, Wilson error bars."""
    plt = _pyplot()
    conditions = _conditions(results)
    labels = ["Avg"] + [condition_label(c) for c in conditions]
    width = 0.8 / max(len(results), 1)
    fig, ax = plt.subplots(figsize=(max(4.0, 1.6 * len(labels)), 3.2))
    for v, (name, row) in enumerate(results.items()):
        rates = [pooled(row.values())] + [row.get(c) for c in conditions]
        xs = [i + (v - (len(results) - 1) / 2) * width for i, rate in enumerate(rates) if rate]
        present = [rate for rate in rates if rate]
        srs = [100 * rate.sr for rate in present]
        errors = [
            [100 * (rate.sr - rate.ci_low) for rate in present],
            [100 * (rate.ci_high - rate.sr) for rate in present],
        ]
        ax.bar(xs, srs, width, yerr=errors, capsize=3, label=variant_label(name))
    ax.set_xticks(range(len(labels)), labels, rotation=15, ha="right")
    ax.set_ylabel("SR (%)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize="small")
    ax.set_title("Success rate (95% Wilson CI)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def learning_curves(curves: Mapping[str, LearningCurve], path: str | Path, metric: str = "SR") -> Path:
    """`metric` (a rate with Wilson intervals: SR, or the share of trials that lifted the object)
    vs training step per variant: one panel per embodiment (pooled over its tasks, shaded Wilson
    band) and, with several embodiments, a Macro panel."""
    plt = _pyplot()
    embodiments = _embodiments([c for curve in curves.values() for _, row in curve for c in row])
    panels = embodiments + (["Macro"] if len(embodiments) > 1 else [])
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.0), squeeze=False)
    for name, curve in curves.items():
        steps = [step for step, _ in curve]
        per_embodiment = [
            {
                e: pooled(r for (emb, _), r in row.items() if emb == e)
                for e in embodiments
                if any(emb == e for emb, _ in row)
            }
            for _, row in curve
        ]
        for ax, panel in zip(axes[0], panels, strict=True):
            if panel == "Macro":
                ax.plot(
                    steps, [100 * macro_sr(rates) for rates in per_embodiment], marker="o", label=variant_label(name)
                )
                continue
            points = [(s, rates[panel]) for s, rates in zip(steps, per_embodiment, strict=True) if panel in rates]
            xs = [s for s, _ in points]
            (line,) = ax.plot(xs, [100 * r.sr for _, r in points], marker="o", label=variant_label(name))
            ax.fill_between(
                xs,
                [100 * r.ci_low for _, r in points],
                [100 * r.ci_high for _, r in points],
                color=line.get_color(),
                alpha=0.2,
            )
    for ax, panel in zip(axes[0], panels, strict=True):
        ax.set_title(f"{panel} {metric}" if panel == "Macro" else f"{panel} (Avg {metric})")
        ax.set_xlabel("training step")
        ax.set_ylabel(f"{metric} (%)")
        ax.set_ylim(0, 100)
    axes[0][-1].legend(fontsize="small")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
