"""`morphformer study calibrate NAME`: what the reference condition's runs (alone) say about the
study's budget, before any variant runs (docs/design/study.md, "Budget and calibration").

- Plateau: the last two curve points are within noise of each other on the same scenes: the trial
  seeds the earlier point evaluated, in every seed's run, paired with the same trials of the last
  point (the final step has more trials; its other scenes can be easier or harder, which is not
  training). No task's, and no robot's (its tasks pooled), two-sided McNemar exact p (a binomial
  test of the discordant pairs) is below 0.05. Uncorrected for the number of tests, so it errs
  towards "train longer"; the robot test catches a rise spread over tasks that each have too few
  curve trials to show it.
- Ceiling: a plateau above `CEILING` leaves variants no room; the fix is a smaller data subset
  (`Budget.subset`), not less training.
- Seeds: the between-seed SD s of the metric at the final step, never taken below the SD the
  evaluation trials alone give (binomial at each task's SR; the seeds' own spread adds to it, so a
  smaller s, or two seeds that tie, is luck). A claim's paired difference then has SD at most
  sqrt(2) s (the two conditions' seed effects independent; pairing the data and the
  scenes can only lower it), and `seeds_for` turns that into the seeds an MDE of 7 points needs.
  From a few seeds s is rough, so its one-sided 95 % upper bound (chi-square, n - 1 degrees of
  freedom) is printed beside it; the study's report measures the SD again on all its seeds.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from morphformer.errors import StudyError
from morphformer.evaluate.rollout import TrialResult
from morphformer.evaluate.stats import SuccessRate, mcnemar_p, wilson_interval
from morphformer.files import write_atomic
from morphformer.study.definitions import Study
from morphformer.study.report import load_summaries, metric_value, pooled_curve
from morphformer.study.results import TRIALS_FILE, TrialKey, read_curve, read_trials, seed_dir
from morphformer.study.verdicts import TARGET_MDE, minimum_detectable_effect, seeds_for

CALIBRATION_FILE = "calibration.json"
PLATEAU_P = 0.05
CEILING = 0.85  # a plateau above this is "near 100 %": shrink the subset


def _mcnemar(pairs: Sequence[tuple[bool, bool]]) -> dict:
    """(earlier, last) successes of the same scenes: both SRs and McNemar's exact two-sided p."""
    up = sum(last and not before for before, last in pairs)
    down = sum(before and not last for before, last in pairs)
    return {
        "before": sum(before for before, _ in pairs) / len(pairs),
        "last": sum(last for _, last in pairs) / len(pairs),
        "scenes": len(pairs),
        "up": up,
        "down": down,
        "p": mcnemar_p(up, down),
    }


def plateau(runs: Sequence[Mapping[TrialKey, TrialResult]], last: int, before: int) -> dict:
    """McNemar between steps `before` and `last` on the scenes both evaluated, each seed's run paired
    with itself, per task and per robot (its tasks' pairs pooled)."""
    pairs: dict[tuple[str, str], list[tuple[bool, bool]]] = {}
    for run in runs:
        for (step, *task, scene), trial in run.items():
            later = run.get((last, *task, scene)) if step == before else None
            if later is not None:
                pairs.setdefault(tuple(task), []).append((trial.success, later.success))
    tasks = {"/".join(task): _mcnemar(found) for task, found in pairs.items()}
    robots = {
        robot: _mcnemar([pair for task, found in pairs.items() if task[0] == robot for pair in found])
        for robot in dict.fromkeys(robot for robot, _ in pairs)
    }
    tests = [*tasks.values(), *robots.values()]
    return {
        "steps": [before, last],
        "tasks": tasks,
        "robots": robots,
        "at_plateau": bool(tasks) and all(t["p"] >= PLATEAU_P for t in tests),
    }


def trial_sd(rates: Mapping[tuple[str, str], SuccessRate], metric: str) -> float:
    """The metric's SD from one run's evaluation trials alone (each task binomial at its SR). The
    metric is linear in the tasks' successes: one success more (or less) on a task moves it by that
    task's weight w, and the variance is the sum of w^2 n p (1 - p)."""
    value, variance = metric_value(rates, metric), 0.0
    for task, rate in rates.items():
        step = 1 if rate.successes < rate.trials else -1
        moved = rate.successes + step
        weight = (
            metric_value({**rates, task: SuccessRate(moved, rate.trials, *wilson_interval(moved, rate.trials))}, metric)
            - value
        ) / step
        variance += weight**2 * rate.trials * rate.sr * (1 - rate.sr)
    return math.sqrt(variance)


def calibrate(study: Study, out: Path) -> dict[str, Any]:
    """The reference condition's curve, plateau test, ceiling and seed arithmetic, from its summaries."""
    reference = study.reference
    seeds = load_summaries(study, out).get(reference.name, {})
    if not seeds:
        raise StudyError(
            f"study {study.name}: {reference.name} has no results under {out}; run `morphformer study run "
            f"{study.name} --conditions {reference.name} --seeds 2 --allow-uncalibrated` first"
        )
    curves = [read_curve(summary) for _, summary in sorted(seeds.items())]
    points = pooled_curve(curves)  # [(step, each task pooled over the seeds)], by step
    metric = study.paper_metric
    curve = [{"step": step, metric: metric_value(rates, metric)} for step, rates in points]
    result: dict[str, Any] = {
        "study": study.name,
        "condition": reference.name,
        "metric": metric,
        "seeds": sorted(seeds),
        "curve": curve,
    }
    runs = [read_trials(seed_dir(out, reference.name, seed) / TRIALS_FILE) for seed in sorted(seeds)]
    result["plateau"] = plateau(runs, points[-1][0], points[-2][0]) if len(points) >= 2 else None
    final = [metric_value(seed_curve[-1][1], metric) for seed_curve in curves]
    result["final"] = float(np.mean(final))
    result["near_ceiling"] = result["final"] > CEILING
    if len(final) >= 2:
        sd = float(np.std(final, ddof=1))
        floor = math.sqrt(np.mean([trial_sd(seed_curve[-1][1], metric) ** 2 for seed_curve in curves]))
        difference_sd = math.sqrt(2) * max(sd, floor)
        result["between_seed_sd"] = sd
        result["trial_sd"] = floor
        dof = len(final) - 1
        result["between_seed_sd_upper_95"] = sd * math.sqrt(dof / stats.chi2.ppf(0.05, dof))
        result["difference_sd_bound"] = difference_sd
        result["mde_at_study_seeds"] = (
            minimum_detectable_effect(difference_sd, study.seeds) if study.seeds >= 2 else None
        )
        result["seeds_for_target"] = seeds_for(difference_sd) if difference_sd > 0 else 2
    return result


def _moved(name: str, test: Mapping[str, Any]) -> str:
    return f"{name} {100 * test['before']:.1f} -> {100 * test['last']:.1f} % on {test['scenes']} scenes (p = {test['p']:.3g})"


def describe(result: Mapping[str, Any], study: Study) -> str:
    """The calibration in sentences: the curve, the plateau verdict, the ceiling and the seeds."""
    metric = result["metric"]
    points = ", ".join(f"{100 * p[metric]:.1f} % at {p['step']}" for p in result["curve"])
    lines = [
        f"{study.name}: {result['condition']} alone, {len(result['seeds'])} seed(s); {metric} {points} "
        f"(each task pooled over the seeds)."
    ]
    found = result["plateau"]
    if found is None:
        lines.append("One curve point only: give the budget curve_points >= 2 to test for a plateau.")
    elif not found["tasks"]:
        before, last = found["steps"]
        lines.append(
            f"No plateau test: no scene has trials at both {before} and {last} (the seeds' {TRIALS_FILE} are missing "
            "or hold other steps); run the reference again to record them."
        )
    else:
        tests = {**found["tasks"], **found["robots"]}
        rising = {name: t for name, t in tests.items() if t["p"] < PLATEAU_P}
        if found["at_plateau"]:
            lines.append(
                f"At its plateau: on the same scenes, no task's or robot's last two points differ (McNemar "
                f"exact p >= {PLATEAU_P} for every task and every robot's pooled tasks; "
                + ", ".join(_moved(name, t) for name, t in found["robots"].items())
                + ")."
            )
        else:
            moved = ", ".join(_moved(name, t) for name, t in rising.items())
            lines.append(f"Not at its plateau: {moved}. Train longer (more train_steps), then calibrate again.")
    if result["near_ceiling"]:
        lines.append(
            f"Final {metric} {100 * result['final']:.1f} % is near the ceiling (> {100 * CEILING:g} %): "
            "shrink the data subset (Budget.subset), not the training."
        )
    if "between_seed_sd" in result:
        mde = result["mde_at_study_seeds"]
        sd, floor = result["between_seed_sd"], result["trial_sd"]
        lines.append(
            f"Between-seed SD of the final {metric}: {100 * sd:.1f} points; "
            + (
                f"below the {100 * floor:.1f} that one run's evaluation trials alone give, which is used instead; "
                if floor > sd
                else f"the evaluation trials alone give {100 * floor:.1f}; "
            )
            + f"a paired difference's SD is at most {100 * result['difference_sd_bound']:.1f}, so "
            + (f"the study's {study.seeds} seeds detect {100 * mde:.1f} points (80 % power) and " if mde else "")
            + f"an MDE of {100 * TARGET_MDE:g} points needs {result['seeds_for_target']} seeds. From "
            f"{len(result['seeds'])} seeds that SD is rough (its one-sided 95 % upper bound: "
            f"{100 * result['between_seed_sd_upper_95']:.1f} points); the study's report measures it again."
        )
    else:
        lines.append("One seed: the between-seed SD is not measured; run --seeds 2 or more to size the study.")
    return "\n".join(lines)


def write(result: Mapping[str, Any], out: Path) -> Path:
    path = Path(out) / CALIBRATION_FILE
    write_atomic(path, json.dumps(result, indent=1) + "\n")
    return path
