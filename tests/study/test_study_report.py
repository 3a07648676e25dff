"""The study report: paper-style cells (SR ± Δ, seed range, bold best / underline second), partial
studies, and a corrupt summary named as such."""

import dataclasses
import json

import pytest
from scipy import stats

from morphformer.errors import StudyError
from morphformer.evaluate.rollout import TaskResult, TrialResult
from morphformer.evaluate.stats import SuccessRate, wilson_interval
from morphformer.study import results
from morphformer.study.definitions import Budget, Claim, Comparison, Condition, Study
from morphformer.study.report import Cell, latex_table, markdown_table, table_cells, write_report

CUBE, CAN, ORANGE = ("panda", "cube_in_bowl"), ("panda", "can_in_mug"), ("so101", "orange_on_plate")
STUDY = Study(
    name="tiny",
    title="a_table",
    conditions=(
        Condition("baseline", "sim_panda/baseline", "pi0.5", paper_sr=19.7),
        Condition("kt", "sim_panda/kt", "KT", paper_sr=36.0),
        Condition("kt_mix", "sim_panda/kt_mix", "KT + Mix-Mask"),
    ),
    budget=Budget(demos=1, train_steps=10, trials=10, calibrated=True),
    claims=(Claim("kt", ">", "baseline", "KT > baseline"),),
    comparisons=(Comparison("kt_mix", "kt", "Mix-Mask added"),),
    seeds=2,
)


def rate(successes, trials=10):
    return SuccessRate(successes, trials, *wilson_interval(successes, trials))


def test_a_cell_pools_the_seeds_and_shows_their_range():
    header, cells = table_cells({"kt": {0: {CUBE: rate(2), CAN: rate(6)}, 1: {CUBE: rate(4), CAN: rate(8)}}})
    assert header == ["Avg", "panda/cube_in_bowl", "panda/can_in_mug"]
    avg, cube, _ = cells["kt"]
    assert avg.sr == pytest.approx(50.0) and avg.spread == pytest.approx(
        (40.0, 60.0)
    )  # 20/40 pooled; seeds 8/20, 12/20
    assert cube.sr == pytest.approx(30.0) and cube.delta == pytest.approx(100 * rate(6, 20).half_width)
    assert cube.spread == pytest.approx((20.0, 40.0))


def test_one_seed_has_no_range_and_several_embodiments_add_macro():
    header, cells = table_cells({"mix": {0: {CUBE: rate(2), ORANGE: rate(6)}}, "panda": {0: {CUBE: rate(5)}}})
    assert header == ["Avg", "Macro", "panda/cube_in_bowl", "so101/orange_on_plate"]
    assert cells["mix"][1] == Cell(pytest.approx(40.0), None, None)  # (20 + 60) / 2
    assert cells["panda"][1] is None and cells["panda"][3] is None  # a single-robot run has no Macro, no SO-101 cell


def test_markdown_and_latex_mark_the_best_bold_and_the_second_underlined():
    rows = {"baseline": {0: {CUBE: rate(2)}}, "kt": {0: {CUBE: rate(6)}, 1: {CUBE: rate(8)}}, "kt_mix": {}}
    markdown = markdown_table(STUDY, rows).splitlines()
    assert markdown[0] == "| Condition | Avg | panda/cube_in_bowl | Paper Avg |"
    assert (
        markdown[3].startswith("| KT | **70.0** ± ")
        and "[60.0–80.0]" in markdown[3]
        and markdown[3].endswith("| 36.0 |")
    )
    assert markdown[2].startswith("| pi0.5 | <ins>20.0</ins> ± ")
    assert markdown[4] == "| KT + Mix-Mask | – | – | – |"  # not run yet
    latex = latex_table(STUDY, rows)
    assert r"\textbf{70.0}{\footnotesize\,$\pm$\," in latex and r"\,[60.0--80.0]}" in latex
    assert r"\uline{20.0}" in latex and r"$\pi_{0.5}$ & " in latex
    assert r"a\_table" in latex and r"\label{tab:study_tiny}" in latex


def _write_seed(out, condition, seed, successes, trials=10, calibrated=True, machine=None):
    outcomes = tuple(TrialResult(s, s < successes, 1.0 if s < successes else None, 5) for s in range(trials))
    result = TaskResult(*CUBE, outcomes, 8)
    header = {
        "study": STUDY.name,
        "condition": condition,
        "seed": seed,
        "trials": trials,
        "curve_trials": None,
        "budget_calibrated": calibrated,
        **({"machine": machine} if machine else {}),
    }
    results.write_summary(results.seed_dir(out, condition, seed) / results.SUMMARY_FILE, header, [(10, {CUBE: result})])


def _write_seeds(out, **successes_per_seed):
    """Each condition's summaries, seed 0, 1, ... with the given successes (of 10)."""
    for condition, successes in successes_per_seed.items():
        for seed, k in enumerate(successes):
            _write_seed(out, condition, seed, k)


def test_a_partial_study_is_reported_as_far_as_it_got(tmp_path):
    _write_seed(tmp_path, "baseline", 0, 2)
    _write_seed(tmp_path, "kt", 0, 9)
    _write_seed(tmp_path, "kt", 1, 8, trials=5)
    text = write_report(STUDY, tmp_path).read_text()
    assert text.startswith("# Study `tiny`: a_table (partial)")
    assert "- pi0.5: 1 of 2 training seeds" in text and "- KT + Mix-Mask: not run yet" in text
    assert "- KT: 5 trials per task, not the budget's 10" in text
    assert (
        'KT > pi0.5 (paper: "KT > baseline"): **one seed: no verdict**. KT minus pi0.5: +70.0 points at training seed 0'
        in text
    )
    assert (
        "pi0.5 has 1 training seed(s): the seed-to-seed variation is not measured, so no claim gets a verdict" in text
    )
    assert (
        "## Measured beyond the paper\n\n- KT + Mix-Mask against KT (Mix-Mask added): **no results yet** (KT + Mix-Mask not run yet)."
        in text
    )
    assert (tmp_path / "table.tex").is_file()


def test_the_baselines_calibration_run_is_kept_and_said_so_and_any_other_early_run_is_flagged(tmp_path):
    _write_seed(tmp_path, "baseline", 0, 2, calibrated=False)  # chose the budget, on the baseline alone
    _write_seed(tmp_path, "baseline", 1, 3)
    _write_seed(tmp_path, "kt", 0, 9, calibrated=False)  # a variant run before the budget was frozen
    _write_seed(tmp_path, "kt", 1, 8)
    text = write_report(STUDY, tmp_path).read_text()
    assert "\n\npi0.5, seed 0: the calibration run that chose this budget (on it alone), kept as its result.\n" in text
    assert "- KT: run before the budget was calibrated (--allow-uncalibrated)" in text
    assert "- pi0.5: run before" not in text
    assert STUDY.reference.name == "baseline"


def test_the_report_says_which_machine_each_run_was_made_on(tmp_path):
    here = results.machine()
    assert (
        set(here) == {"cpu", "cores", "torch_threads", "python", "torch", "mujoco"}
        and here["cpu"]
        and here["cores"] >= 1
    )
    assert here["torch_threads"] >= 1
    _write_seed(tmp_path / "one", "baseline", 0, 2, machine=here)
    _write_seed(tmp_path / "one", "kt", 0, 3, machine=here)
    text = write_report(STUDY, tmp_path / "one").read_text()
    assert (
        f"\n\nRun on {here['cpu']} ({here['cores']} cores; torch {here['torch']}, MuJoCo {here['mujoco']}).\n" in text
    )
    _write_seed(tmp_path / "two", "baseline", 0, 2, machine={**here, "cpu": "Another CPU"})
    _write_seed(tmp_path / "two", "kt", 0, 3)  # a summary from before results recorded the machine
    text = write_report(STUDY, tmp_path / "two").read_text()
    assert "Run on several machines, whose results are not comparable trial for trial:" in text
    assert "\n- Another CPU (" in text and ": pi0.5 seed 0\n" in text
    assert "\n- a machine not recorded (run before results recorded it): KT seed 0\n" in text


def test_a_corrupt_summary_is_one_error_naming_the_file_and_the_fix(tmp_path):
    path = results.seed_dir(tmp_path, "kt", 0) / results.SUMMARY_FILE
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"curve": [{"step": 10, "results": {"panda/cube_in_bowl": {"successes": 3}}}]}))
    with pytest.raises(
        StudyError, match=r"summary.json: not a study summary \(KeyError: 'trials'\); delete it and rerun"
    ):
        write_report(STUDY, tmp_path)
    path.write_text("{not json")
    with pytest.raises(StudyError, match="not a study summary"):
        write_report(STUDY, tmp_path)


def test_a_report_without_any_result_says_what_to_run(tmp_path):
    with pytest.raises(StudyError, match="run `morphformer study run tiny` first"):
        write_report(STUDY, tmp_path)


def test_the_report_says_how_much_the_seeds_vary_and_what_the_study_can_detect(tmp_path):
    _write_seeds(tmp_path, baseline=(2, 6, 4), kt=(5, 7, 9), kt_mix=(5, 5, 9))
    text = write_report(STUDY, tmp_path).read_text()
    # pi0.5's Avg SRs 20, 60, 40 %: SD 20 points; binomial at most sqrt(0.4 * 0.6 / 10) = 15.5 points
    assert "Between-seed SD of pi0.5's Avg SR over its 3 seeds: 20.0 points" in text and "at most 15.5." in text
    # KT - pi0.5 = +30, +10, +50 (SD 20); KT + Mix-Mask - KT = 0, -20, 0 (SD 11.5): pooled sqrt((400 + 133.3) / 2)
    assert "Pooled SD of the 2 paired differences: 16.3 points (df 4)." in text
    assert "paired t-test over 3 seeds has 80 % power" in text  # the seeds that ran, more than the design's 2
    assert "KT minus pi0.5, paired over 3 seeds: +30.0 points, 95 % CI [-19.7, +79.7]" in text
    assert "Per seed 50.0 vs 20.0, 70.0 vs 60.0, 90.0 vs 40.0." in text
    assert "trial-level precision only" in text.split("## Between")[0]  # the table's legend says so
    # KT > pi0.5 is the one claim of a direction (>= is a margin test); its interval crosses 0
    assert (
        "Of the 1 claim(s) of a direction with two seeds or more, chance alone would reproduce or contradict about 0.1"
        in text
    )
    assert "None is reproduced or contradicted." in text


def test_the_report_gives_each_resolved_claim_its_p_and_benjamini_hochberg_q(tmp_path):
    _write_seeds(tmp_path, baseline=(2, 3, 4), kt=(6, 8, 9))
    text = write_report(STUDY, tmp_path).read_text()
    p = stats.ttest_1samp([0.4, 0.5, 0.5], 0.0).pvalue  # KT - pi0.5 per seed; q = p over the one claim
    assert f"over those claims: KT > pi0.5 reproduced (p = {p:.2g}, q = {p:.2g})." in text


def test_a_resolved_claim_on_one_robot_names_its_metric(tmp_path):
    study = dataclasses.replace(STUDY, claims=(Claim("kt", ">", "baseline", "KT > baseline", metric="panda"),))
    _write_seeds(tmp_path, baseline=(2, 3, 4), kt=(6, 8, 9))
    text = write_report(study, tmp_path).read_text()
    assert "over those claims: KT > pi0.5, panda reproduced (p = " in text
