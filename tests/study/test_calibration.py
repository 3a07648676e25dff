"""`study calibrate`: the reference's plateau (McNemar per task and per robot between the last two curve points,
on the same scenes),
the ceiling, and the seeds the between-seed SD asks for."""

import json
import math

import pytest

from morphformer.cli import main
from morphformer.errors import StudyError
from morphformer.evaluate.rollout import TaskResult, TrialResult
from morphformer.study import results
from morphformer.study.calibration import CALIBRATION_FILE, calibrate, describe
from morphformer.study.definitions import Budget, Condition, Study
from morphformer.study.verdicts import seeds_for

CUBE, CAN = ("panda", "cube_in_bowl"), ("panda", "can_in_mug")
STUDY = Study(
    name="tiny",
    title="a table",
    conditions=(Condition("baseline", "sim_panda/baseline", "pi0.5"), Condition("kt", "sim_panda/kt", "KT")),
    budget=Budget(demos=1, train_steps=20, trials=100, curve_points=2, curve_trials=100),
    seeds=6,
)


def _result(task, successes, trials=100):
    """Scenes 0..n-1 succeed, or those of `successes` where it is a range."""
    scenes = range(successes) if isinstance(successes, int) else successes
    return TaskResult(*task, tuple(TrialResult(s, s in scenes, None, 5) for s in range(trials)), 8)


def _write(out, seed, points, condition="baseline"):
    """points: [(step, {task: successes of 100, a range of succeeding scenes, or a TaskResult})]."""
    header = {"study": STUDY.name, "condition": condition, "seed": seed, "trials": 100, "curve_trials": 100}
    rows = [
        (step, {task: n if isinstance(n, TaskResult) else _result(task, n) for task, n in counts.items()})
        for step, counts in points
    ]
    run_dir = results.seed_dir(out, condition, seed)
    results.write_summary(run_dir / results.SUMMARY_FILE, header, rows)
    trials = {(step, *task, t.seed): t for step, found in rows for task, r in found.items() for t in r.trials}
    results.write_trials(run_dir / results.TRIALS_FILE, trials)


def test_a_flat_curve_is_at_its_plateau_and_the_seed_sd_sizes_the_study(tmp_path):
    _write(tmp_path, 0, [(10, {CUBE: 50, CAN: 40}), (20, {CUBE: 52, CAN: 42})])
    _write(tmp_path, 1, [(10, {CUBE: 58, CAN: 50}), (20, {CUBE: 60, CAN: 46})])
    _write(tmp_path, 0, [(10, {CUBE: 99, CAN: 99}), (20, {CUBE: 100, CAN: 100})], condition="kt")  # never read
    result = calibrate(STUDY, tmp_path)
    assert result["plateau"]["at_plateau"] and result["seeds"] == [0, 1]
    assert result["curve"][-1] == {"step": 20, "Avg": pytest.approx(200 / 400)}
    assert result["between_seed_sd"] == pytest.approx(0.06 / math.sqrt(2))  # final Avg 47 and 53 %
    assert result["trial_sd"] < result["between_seed_sd"]  # 200 trials a seed: about 3.5 points
    assert result["difference_sd_bound"] == pytest.approx(0.06)  # x sqrt(2)
    assert result["seeds_for_target"] == seeds_for(0.06)
    # one degree of freedom: the upper bound is s / sqrt(chi2_0.05(1)) ~ 16 s
    assert result["between_seed_sd_upper_95"] == pytest.approx(result["between_seed_sd"] / math.sqrt(0.00393), rel=1e-3)
    assert not result["near_ceiling"]
    text = describe(result, STUDY)
    assert "At its plateau" in text and f"needs {seeds_for(0.06)} seeds" in text


def test_seeds_that_tie_do_not_size_the_study_below_the_trials_own_noise(tmp_path):
    """Two seeds with the same final SR measure a between-seed SD of 0; one run's 200 trials alone
    spread its Avg by about 3.5 points, so the seeds are sized from that floor, not from 0."""
    for seed in (0, 1):
        _write(tmp_path, seed, [(10, {CUBE: 50, CAN: 40}), (20, {CUBE: 52, CAN: 42})])
    result = calibrate(STUDY, tmp_path)
    floor = math.sqrt(100 * (0.52 * 0.48 + 0.42 * 0.58)) / 200  # Avg = (successes of both tasks) / 200
    assert result["between_seed_sd"] == 0 and result["trial_sd"] == pytest.approx(floor)
    assert result["difference_sd_bound"] == pytest.approx(math.sqrt(2) * floor)
    assert result["seeds_for_target"] == seeds_for(math.sqrt(2) * floor) > 2
    assert f"below the {100 * floor:.1f} that one run's evaluation trials alone give" in describe(result, STUDY)


def test_a_rising_task_is_not_a_plateau_and_a_high_one_asks_for_less_data(tmp_path):
    _write(tmp_path, 0, [(10, {CUBE: 60, CAN: 88}), (20, {CUBE: 85, CAN: 92})])
    result = calibrate(STUDY, tmp_path)
    cube = result["plateau"]["tasks"]["panda/cube_in_bowl"]
    assert not result["plateau"]["at_plateau"] and cube["p"] < 0.05
    assert result["plateau"]["tasks"]["panda/can_in_mug"]["p"] >= 0.05
    assert result["near_ceiling"] and "between_seed_sd" not in result  # one seed: no SD
    text = describe(result, STUDY)
    assert "Not at its plateau: panda/cube_in_bowl 60.0 -> 85.0 % on 100 scenes" in text
    assert "shrink the data subset" in text and "One seed" in text


def test_a_rise_spread_over_a_robots_tasks_is_not_a_plateau(tmp_path):
    """Each of four tasks rises 10 points (10 scenes lost, 20 won), too little to show in 100 scenes
    alone (p ~ 0.1); the robot's 400 pooled scenes show it (60 -> 70 %, p < 0.01): the 80k
    sim_base's Panda case."""
    tasks = [("panda", name) for name in ("cube_in_bowl", "can_in_mug", "ball_in_bin", "lime_in_bowl")]
    _write(tmp_path, 0, [(10, dict.fromkeys(tasks, range(60))), (20, dict.fromkeys(tasks, range(10, 80)))])
    found = calibrate(STUDY, tmp_path)["plateau"]
    assert all(t["p"] >= 0.05 for t in found["tasks"].values())
    assert found["robots"]["panda"]["p"] < 0.01 and not found["at_plateau"]
    assert "Not at its plateau: panda 60.0 -> 70.0 % on 400 scenes" in describe(calibrate(STUDY, tmp_path), STUDY)


def test_the_plateau_compares_the_same_scenes_not_the_final_steps_other_ones(tmp_path):
    """The last point runs 300 trials, the one before 100 (the first 100 scenes). Scenes 100-299
    are easier here: pooled, the SR rises 70 -> 90 %; on the 100 scenes both ran, nothing moved
    (the droid_variants_apft calibration's can_in_mug, 2026-12-24)."""
    final = _result(CUBE, [*range(70), *range(100, 300)], trials=300)
    _write(tmp_path, 0, [(10, {CUBE: 70}), (20, {CUBE: final})])
    found = calibrate(STUDY, tmp_path)["plateau"]
    cube = found["tasks"]["panda/cube_in_bowl"]
    assert found["at_plateau"] and found["steps"] == [10, 20]
    assert (cube["scenes"], cube["before"], cube["last"], cube["up"], cube["down"], cube["p"]) == (
        100,
        0.7,
        0.7,
        0,
        0,
        1,
    )


def test_mcnemar_counts_the_scenes_that_changed_in_each_seeds_run(tmp_path):
    """Seed 0 wins 6 scenes and loses 1, seed 1 wins 4 and loses 1: p is the binomial test of 10 of
    12 discordant pairs (scipy), whatever each seed's SR."""
    from scipy import stats

    _write(tmp_path, 0, [(10, {CUBE: range(1, 51)}), (20, {CUBE: range(2, 57)})])
    _write(tmp_path, 1, [(10, {CUBE: range(1, 31)}), (20, {CUBE: range(2, 35)})])
    cube = calibrate(STUDY, tmp_path)["plateau"]["tasks"]["panda/cube_in_bowl"]
    assert (cube["scenes"], cube["up"], cube["down"]) == (200, 10, 2)
    assert cube["p"] == pytest.approx(stats.binomtest(10, 12).pvalue)


def test_the_command_writes_the_file_and_refuses_a_study_without_results(tmp_path, capsys, monkeypatch):
    from morphformer.study import definitions

    monkeypatch.setitem(definitions.STUDIES, STUDY.name, STUDY)
    with pytest.raises(StudyError, match=r"baseline has no results.*--conditions baseline"):
        calibrate(STUDY, tmp_path)
    assert main(["study", "calibrate", "tiny", "--out", str(tmp_path)]) == 2
    assert "--allow-uncalibrated" in capsys.readouterr().err
    _write(tmp_path, 0, [(10, {CUBE: 50}), (20, {CUBE: 50})])
    assert main(["study", "calibrate", "tiny", "--out", str(tmp_path)]) == 0
    assert json.loads((tmp_path / CALIBRATION_FILE).read_text())["plateau"]["at_plateau"]


def test_without_trial_files_there_is_no_plateau_test_and_it_says_why(tmp_path):
    _write(tmp_path, 0, [(10, {CUBE: 50}), (20, {CUBE: 90})])
    (results.seed_dir(tmp_path, "baseline", 0) / results.TRIALS_FILE).unlink()
    result = calibrate(STUDY, tmp_path)
    assert not result["plateau"]["at_plateau"] and result["plateau"]["tasks"] == {}
    assert "No plateau test: no scene has trials at both 10 and 20" in describe(result, STUDY)
