"""Paper-style tables and plots."""

from morphformer.evaluate.report import (
    bar_chart,
    latex_table,
    learning_curves,
    markdown_table,
    progress_table,
    variant_label,
)
from morphformer.evaluate.rollout import TaskResult, TrialResult
from morphformer.evaluate.stats import success_rate


def rate(k: int, n: int = 300):
    return success_rate([True] * k + [False] * (n - k))


RESULTS = {
    "baseline": {("panda", "pick"): rate(55), ("panda", "place"): rate(47), ("so101", "pick"): rate(75)},
    "kt_mix_film": {("panda", "pick"): rate(17), ("panda", "place"): rate(233), ("so101", "pick"): rate(176)},
}


def test_variant_labels_follow_the_paper():
    assert variant_label("baseline") == "pi0.5"
    assert variant_label("kt_mix_film") == "KT + Mix-Mask + FiLM"
    assert variant_label("kt_mix_film_akt") == "KT + Mix-Mask + FiLM + AKT (M=1)"
    assert variant_label("my_custom") == "my_custom"


def test_markdown_table_has_sr_plus_minus_delta_per_task_avg_and_macro():
    table = markdown_table(RESULTS)
    header, rule, base, ours = table.strip().splitlines()
    assert header == "| Variant | Avg | Macro | panda/pick | panda/place | so101/pick |"
    assert rule == "|---|---:|---:|---:|---:|---:|"
    # baseline panda/pick: 55/300 = 18.3 +- 4.4 (Wilson); Avg pools 177/900 = 19.7
    assert base.startswith("| pi0.5 | 19.7 ± 2.6 | ")
    assert "| **18.3** ± 4.4 |" in base  # the baseline wins this column
    # Macro = mean of per-embodiment SR: panda (55+47)/600 = 17.0, so101 25.0 -> 21.0
    assert "| 21.0 |" in base
    # 426/900 = 47.3; Macro = (250/600 + 176/300) / 2 = 50.2
    assert ours.startswith("| KT + Mix-Mask + FiLM | **47.3** ± 3.3 | **50.2** | 5.7 ± 2.7 |")


def test_single_embodiment_table_has_no_macro_column():
    table = markdown_table({name: {c: r for c, r in row.items() if c[0] == "panda"} for name, row in RESULTS.items()})
    assert "Macro" not in table.splitlines()[0]


def test_latex_table_marks_best_bold_and_second_underlined():
    rows = dict(RESULTS, kt={("panda", "pick"): rate(30), ("panda", "place"): rate(100), ("so101", "pick"): rate(90)})
    tex = latex_table(rows)
    assert r"\toprule" in tex and r"\bottomrule" in tex
    assert r"panda/pick & panda/place & so101/pick \\" in tex
    line = next(line for line in tex.splitlines() if line.startswith("KT + Mix-Mask"))
    assert line.startswith(r"KT + Mix-Mask + FiLM & \textbf{47.3}{\footnotesize\,$\pm$\,3.3}")
    assert r"\uline{10.0}" in next(line for line in tex.splitlines() if line.startswith("KT &"))
    assert r"$\pi_{0.5}$ &" in tex


def test_plots_are_written(tmp_path):
    bars = bar_chart(RESULTS, tmp_path / "sr.png")
    curves = {
        name: [
            (step, {c: rate(min(300, k * step // 100)) for c, k in [(("panda", "pick"), 20), (("so101", "pick"), 40)]})
            for step in (100, 200, 300)
        ]
        for name in RESULTS
    }
    curve = learning_curves(curves, tmp_path / "curve.png")
    for path in (bars, curve):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size > 5_000


def test_progress_table_gives_lifted_share_and_closest_approach_per_task():
    def result(task, lifts, distances):
        trials = tuple(
            TrialResult(i, False, None, 10, lift, d, 0.25)
            for i, (lift, d) in enumerate(zip(lifts, distances, strict=True))
        )
        return TaskResult("panda", task, trials, replan_steps=8)

    results = {
        "baseline": {("panda", "pick"): result("pick", [0.0, 0.0], [0.10, 0.20])},
        "kt_mix_film": {("panda", "pick"): result("pick", [0.1, 0.0], [0.0, 0.04])},
    }
    title, _, header, rule, base, ours = progress_table(results).strip().splitlines()
    assert "3 cm" in title and header == "| Variant | panda/pick |" and rule == "|---|---:|"
    assert base.startswith("| pi0.5 | 0 ± ") and base.endswith("; 15.0 of 25.0 cm |")
    assert ours.startswith("| KT + Mix-Mask + FiLM | 50 ± ") and ours.endswith("; 2.0 of 25.0 cm |")


def test_rows_of_different_task_sets_have_marked_unranked_averages():
    """(was: each row's Avg over a different task set, side by side, with no note)"""
    mixed = {"baseline": RESULTS["baseline"], "kt_mix_film": {("panda", "pick"): rate(17)}}
    lines = markdown_table(mixed).strip().splitlines()
    base, ours, note = lines[2], lines[3], lines[-1]
    assert base.startswith("| pi0.5 | 19.7 ± 2.6† | 21.0† | **18.3** ± 4.4 |")  # Avg not bold: not comparable
    assert ours.startswith("| KT + Mix-Mask + FiLM | 5.7 ± 2.7† | – | 5.7 ± 2.7 | – | – |")
    assert note.startswith("† The rows scored different task sets")
    assert "tasks per row: pi0.5 3, KT + Mix-Mask + FiLM 1" in note
    assert "†" not in markdown_table(RESULTS)  # same task sets: no mark
