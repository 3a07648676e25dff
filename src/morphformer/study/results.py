"""The small files of a study run, `<out>/<condition>/seed_<k>/` (committed to the repo):

- `condition.json`: what the results were made with (the resolved training config without paths,
  demos, evaluation settings). A later run with another configuration is refused, never mixed in.
- `trials.csv`: one row per trial, `step, embodiment, task, seed, success, ...` (TRIAL_FIELDS), for
  every evaluated checkpoint step. Rewritten whole after each finished block of trials.
- `summary.json`: per evaluated step and task, SR with its Wilson interval (TaskResult.summary()),
  and the machine it was written on (`machine()`); written last, so it marks the condition and seed
  as finished. Built from trials.csv only.

Every file is written to a temporary name and renamed (atomic on POSIX): a kill leaves the old file
or the new one, never half of one.
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
from collections.abc import Mapping
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

from morphformer.errors import StudyError
from morphformer.evaluate.rollout import TRIAL_FIELDS, Condition, TaskResult, TrialResult
from morphformer.evaluate.stats import SuccessRate
from morphformer.files import write_atomic

CONDITION_FILE = "condition.json"
TRIALS_FILE = "trials.csv"
SUMMARY_FILE = "summary.json"
CSV_FIELDS = ("step", "embodiment", "task", *TRIAL_FIELDS)
TrialKey = tuple[int, str, str, int]  # (checkpoint step, embodiment, task, trial seed)
Curve = list[tuple[int, dict[Condition, SuccessRate]]]  # (step, per-task SR), by step


def seed_dir(out: Path, condition: str, seed: int) -> Path:
    return Path(out) / condition / f"seed_{seed}"


def _corrupt(path: Path, what: str, err: Exception, fix: str) -> StudyError:
    return StudyError(f"{path}: not a study {what} ({type(err).__name__}: {err}); {fix}")


# ---- trials.csv ------------------------------------------------------------------------------


def write_trials(path: Path, trials: Mapping[TrialKey, TrialResult]) -> None:
    """All rows, sorted by (step, embodiment, task, seed), so a file depends on its trials only."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for (step, embodiment, task, _), trial in sorted(trials.items()):
        writer.writerow({"step": step, "embodiment": embodiment, "task": task, **asdict(trial)})
    write_atomic(path, buffer.getvalue())


def _optional_float(text: str) -> float | None:
    return None if text == "" else float(text)


_PARSE = {"seed": int, "steps": int, "success": {"True": True, "False": False}.__getitem__}


def read_trials(path: Path) -> dict[TrialKey, TrialResult]:
    """trials.csv -> {(step, embodiment, task, seed): TrialResult}; {} when there is none yet."""
    if not path.is_file():
        return {}
    trials = {}
    try:
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            if tuple(reader.fieldnames or ()) != CSV_FIELDS:
                raise ValueError(f"columns {reader.fieldnames}, expected {list(CSV_FIELDS)}")
            for row in reader:
                values = {f.name: _PARSE.get(f.name, _optional_float)(row[f.name]) for f in fields(TrialResult)}
                trials[(int(row["step"]), row["embodiment"], row["task"], values["seed"])] = TrialResult(**values)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise _corrupt(path, "trials file", err, "delete it to run its trials again") from err
    return trials


def task_results(
    trials: Mapping[TrialKey, TrialResult], step: int, condition: Condition, seeds: range, replan_steps: int
) -> TaskResult:
    """The trials of `seeds` at one step and task as a TaskResult (all must be present)."""
    rows = tuple(trials[(step, *condition, seed)] for seed in seeds)
    return TaskResult(condition[0], condition[1], rows, replan_steps)


# ---- condition.json and summary.json -------------------------------------------------------


def machine() -> dict[str, Any]:
    """The CPU, core count, torch's thread count and library versions a run was made with: one
    config gives different successes on another CPU (MuJoCo's contacts and float rounding differ),
    and different weights with another thread count (the order of float sums), so results say where."""
    import mujoco
    import torch

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next((line.split(":", 1)[1].strip() for line in info if line.startswith("model name")), cpu)
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "mujoco": mujoco.__version__,
    }


def check_condition(path: Path, made_with: dict[str, Any]) -> None:
    """Writes condition.json on first use; refuses results that another configuration made."""
    if not path.is_file():
        write_atomic(path, json.dumps(made_with, indent=1, sort_keys=True) + "\n")
        return
    try:
        recorded = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise _corrupt(
            path, "condition file", err, f"delete its folder {path.parent} to rerun that condition and seed"
        ) from err
    if recorded != made_with:
        key = _first_difference(recorded, made_with)
        raise StudyError(
            f"{path.parent} holds results made with another configuration (first difference: {key}); the study's definition "
            f"or its presets changed since. Move {path.parent} away (or pass another --out) to rerun it, or restore the definition"
        )


def _first_difference(a: Any, b: Any, where: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                return _first_difference(a.get(key), b.get(key), f"{where}.{key}" if where else key)
    return f"{where or 'value'}: {a!r} then, {b!r} now"


def write_summary(path: Path, header: dict[str, Any], points: list[tuple[int, dict[Condition, TaskResult]]]) -> None:
    """summary.json: `header` plus, per evaluated step, each task's TaskResult.summary(); `results`
    repeats the final step's."""
    curve = [
        {"step": step, "results": {f"{e}/{t}": r.summary() for (e, t), r in rows.items()}} for step, rows in points
    ]
    write_atomic(path, json.dumps({**header, "curve": curve, "results": curve[-1]["results"]}, indent=1) + "\n")


def read_summary(path: Path) -> dict[str, Any]:
    """A summary.json, checked enough that the report can read its curve."""
    try:
        summary = json.loads(path.read_text())
        if not isinstance(summary, dict):
            raise ValueError("not a JSON object")
        read_curve(summary)
        int(summary["trials"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        fix = "delete it and rerun `morphformer study run`: it is rebuilt from trials.csv, nothing is recomputed"
        raise _corrupt(path, "summary", err, fix) from err
    return summary


def read_curve(summary: Mapping[str, Any]) -> Curve:
    """(step, {(embodiment, task): SuccessRate}) of every evaluated step of a summary, by step."""
    curve = []
    for point in summary["curve"]:
        rates = {}
        for label, r in point["results"].items():
            rate = SuccessRate(
                int(r["successes"]),
                int(r["trials"]),
                float(r["ci_low"]),
                float(r["ci_high"]),
                r["mean_time_to_success"],
            )
            if not 0 <= rate.successes <= rate.trials or rate.trials < 1:
                raise ValueError(f"{label} at step {point['step']}: {rate.successes} successes of {rate.trials} trials")
            rates[(r["embodiment"], r["task"])] = rate
        curve.append((int(point["step"]), rates))
    if not curve:
        raise ValueError("no evaluated step")
    return sorted(curve, key=lambda p: p[0])
