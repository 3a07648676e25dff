"""`morphformer quickstart`: the main job on one CPU machine, end to end.

1. collect scripted-expert demonstrations (with DART noise) for the Panda tasks and the SO-101 task,
2. train the vanilla pi0.5 baseline and KT + Mix-Mask + FiLM side by side on the Panda:SO-101 = 8:2
   mixture (the `sim_panda_so101` preset: the state track; the Panda predicts joint targets relative
   to its state, at DROID's 15 Hz),
3. evaluate both on held-out scenes (seeded trials, Wilson 95 % intervals), also at intermediate
   checkpoints for the learning curves,
4. write the report folder: table.md, table.tex, sr_bar.png, learning_curves.png, lift_curves.png, trials/,
   data/, checkpoints/, logs/, summary.json.

The plan's stage costs were measured on the reference 2-core machine (docs/design/learning.md);
the job prints its time estimate before it starts and the measured time of each stage. A finished
report is never replaced without `--overwrite`; `--smoke` writes to its own folder.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import shutil
import signal
import sys
import time
from collections.abc import Mapping
from concurrent.futures import Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from morphformer.errors import ConfigError, Terminated, TrainingStopped

VARIANTS = ("baseline", "kt_mix_film")
PROGRESS_SECONDS = 60  # how often side-by-side training reports its steps
PROTOCOL = "sim_panda_so101"  # train/presets.py: the state track, Panda:SO-101 = 8:2


def conditions() -> tuple[tuple[str, str], ...]:
    """(embodiment, task) of the protocol's datasets, in its order."""
    from morphformer.train.presets import SIM_PANDA_SO101

    return tuple((e, t) for e, t, _ in SIM_PANDA_SO101)


@dataclass(frozen=True)
class StageCosts:
    """Seconds per unit of work on the reference 2-core machine, measured (see the design page)."""

    per_episode: float  # one expert episode collected and written (state mode), wall time with `workers`
    per_train_step: float  # one step of the slower variant, `train_processes` variants side by side
    per_trial: float  # one evaluation trial (env steps + its share of batched inference), wall time
    overhead: float  # imports, process start-up, env and model construction, report


@dataclass(frozen=True)
class QuickstartPlan:
    name: str
    episodes: int  # successful demonstrations per task
    train_steps: int
    batch_size: int
    trials: int  # final evaluation: trials per task per variant
    curve_points: int  # intermediate checkpoints evaluated for the learning curves
    curve_trials: int  # trials per task at each intermediate point
    replan_steps: int
    num_envs: int
    workers: int  # processes for collection and evaluation
    train_processes: int  # variants trained side by side (1: one after the other, in this process)
    max_steps: int | None  # cap on evaluation episode length (None: the task's time limit)
    costs: StageCosts

    def estimate(self) -> dict[str, float]:
        """Seconds per stage, from the measured unit costs."""
        tasks = len(conditions())
        evaluations = len(VARIANTS) * tasks * (self.trials + self.curve_points * self.curve_trials)
        return {
            "collect": self.costs.per_episode * self.episodes * tasks,
            "train": self.costs.per_train_step * self.train_steps * math.ceil(len(VARIANTS) / self.train_processes),
            "evaluate": self.costs.per_trial * evaluations,
            "other": self.costs.overhead,
        }

    def describe(self) -> str:
        est, tasks = self.estimate(), len(conditions())
        return (
            f"quickstart ({self.name}): collect {tasks} tasks x {self.episodes} episodes (~{est['collect'] / 60:.1f} min), "
            f"train {' and '.join(VARIANTS)} for {self.train_steps} steps of batch {self.batch_size} (~{est['train'] / 60:.1f} min), "
            f"evaluate {tasks} tasks x {self.trials} trials per variant"
            + (f" + {self.curve_points} curve points x {self.curve_trials} trials" if self.curve_points else "")
            + f" (~{est['evaluate'] / 60:.1f} min): about {sum(est.values()) / 60:.0f} min in total on 2 CPU cores"
        )


FULL = QuickstartPlan(
    name="full",
    episodes=100,
    train_steps=6000,
    batch_size=32,
    trials=50,
    curve_points=3,
    curve_trials=20,
    replan_steps=8,
    num_envs=10,
    workers=2,
    train_processes=2,
    max_steps=None,
    costs=StageCosts(per_episode=0.35, per_train_step=0.165, per_trial=0.5, overhead=60),  # 2026-12-16, idle machine
)
SMOKE = QuickstartPlan(
    name="smoke",
    episodes=2,
    train_steps=6,
    batch_size=4,
    trials=2,
    curve_points=1,
    curve_trials=1,
    replan_steps=8,
    num_envs=2,
    workers=1,
    train_processes=1,
    max_steps=24,
    costs=StageCosts(per_episode=1.2, per_train_step=0.5, per_trial=1.0, overhead=40),
)
DEFAULT_OUT = {"full": Path("runs/quickstart"), "smoke": Path("runs/quickstart_smoke")}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--smoke", action="store_true", help="tiny everything: the same pipeline in <= 3 min (CI)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="report folder (default runs/quickstart; runs/quickstart_smoke with --smoke)",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a finished report in --out (its checkpoints, trials and summary)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object (per-variant, per-task SR and CI) as the last line"
    )


class _Log:
    """Progress lines on stdout and in logs/quickstart.log."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.file = path.open("a")
        self.start = time.perf_counter()

    def __call__(self, message: str) -> None:
        line = f"[{time.perf_counter() - self.start:6.0f} s] {message}"
        print(line, flush=True)
        self.file.write(line + "\n")
        self.file.flush()


def _collect(plan: QuickstartPlan, out: Path, log: _Log) -> dict[tuple[str, str], Path]:
    """One state-track dataset per task under out/data, recorded in the action mode its preset binding
    reads; a dataset already there with enough episodes (from demonstration seeds, not evaluation
    ones, collected the same way) is kept."""
    from morphformer.data.actions import COMMAND_MODE
    from morphformer.data.dataset import recorded_sidecar
    from morphformer.sim import collect
    from morphformer.train.presets import PRESETS

    roots = {}
    for spec, (embodiment, task) in zip(PRESETS[PROTOCOL].datasets, conditions(), strict=True):
        root = out / "data" / f"{embodiment}_{task}"
        roots[(embodiment, task)] = root
        mode = COMMAND_MODE[spec.action_space]
        made = recorded_sidecar(root)
        seeds = made.get("seeds", ())
        if (
            len(seeds) >= plan.episodes
            and min(seeds) >= collect.DEMO_SEED
            and made.get("obs_mode") == "state"
            and made.get("action_mode") == mode
        ):
            log(f"collect {embodiment}/{task}: reusing {root}")
            continue
        config = collect.CollectConfig(
            embodiment,
            task,
            plan.episodes,
            root,
            workers=plan.workers,
            obs_mode="state",
            action_mode=mode,
            overwrite=True,
        )
        start = time.perf_counter()
        if collect.collect(config).short:
            raise ConfigError(
                f"collect {embodiment}/{task}: the expert fell short of {plan.episodes} episodes; see the warning above"
            )
        log(f"collect {embodiment}/{task}: {plan.episodes} episodes in {time.perf_counter() - start:.0f} s")
    return roots


def train_config(plan: QuickstartPlan, variant: str, roots: Mapping[tuple[str, str], Path], out: Path):
    """The `sim_panda_so101/<variant>` preset on the datasets collected into `roots`, sized by the plan."""
    import dataclasses

    from morphformer.train.presets import PRESETS

    preset = PRESETS[f"{PROTOCOL}/{variant}"]
    datasets = tuple(
        dataclasses.replace(spec, repo_id=f"local/quickstart_{e}_{t}", root=str(roots[(e, t)]))
        for spec, (e, t) in zip(preset.datasets, conditions(), strict=True)
    )
    steps = plan.train_steps
    save_every = max(1, steps // (plan.curve_points + 1))
    return preset.replace(
        datasets=datasets,
        steps=steps,
        batch_size=plan.batch_size,
        warmup_steps=min(steps // 10, preset.warmup_steps),
        save_interval=save_every,
        log_interval=max(1, steps // 20),
        keep_checkpoints=0,
        num_workers=0,
        output_dir=str(out / "checkpoints" / variant),
    )


def _train_one(config, threads: int | None = None) -> tuple[Path, float]:
    """One training run: (last checkpoint, seconds). `threads`: torch threads of a worker process."""
    import torch

    from morphformer.train.trainer import train

    if threads is not None:
        torch.set_num_threads(threads)
    start = time.perf_counter()
    last = train(config, show_progress=False)
    return last, time.perf_counter() - start


def _train_all(configs: Mapping[str, object], processes: int, log: _Log) -> dict[str, Path]:
    """Fresh runs into out/checkpoints/<variant> (a previous quickstart's runs there are replaced).
    processes > 1: the variants train side by side, each with an equal share of the cores."""
    for variant, config in configs.items():
        if config.run_dir.exists():
            log(f"train {variant}: replacing the previous run in {config.run_dir}")
            shutil.rmtree(config.run_dir)
    steps = next(iter(configs.values())).steps
    log(f"train {', '.join(configs)}: {steps} steps each, {processes} at a time (metrics in checkpoints/<variant>/)")
    if processes == 1:
        finished = {variant: _train_one(config) for variant, config in configs.items()}
    else:
        threads = max(1, (os.cpu_count() or 1) // processes)
        with ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {variant: pool.submit(_train_one, config, threads) for variant, config in configs.items()}
            try:
                while wait(futures.values(), timeout=PROGRESS_SECONDS).not_done:
                    log("train " + ", ".join(_progress(variant, config) for variant, config in configs.items()))
            except Terminated:
                _stop_side_by_side(futures)
            finished = {variant: future.result() for variant, future in futures.items()}
    for variant, (last, seconds) in finished.items():
        log(f"train {variant}: {steps} steps in {seconds:.0f} s -> {last}")
    return {variant: config.run_dir for variant, config in configs.items()}


def _stop_side_by_side(futures: Mapping[str, Future]) -> None:
    """A `kill` (SIGTERM) of this process alone: passes it on to the training workers, waits for each
    to save the step it reached, then raises one TrainingStopped naming every run's checkpoint. (Ctrl-C
    at a terminal reaches the workers already; a second signal to them would stop them at once.)"""
    for worker in multiprocessing.active_children():
        os.kill(worker.pid, signal.SIGTERM)
    wait(futures.values())
    lines = []
    for variant, future in futures.items():
        error = future.exception()
        if error is None:
            lines.append(f"{variant} had finished")
        elif isinstance(error, TrainingStopped):
            lines.append(f"{variant} {str(error).split('; ')[0].removeprefix('SIGTERM ')}")
        else:  # stopped before its trainer had started: nothing of it was saved
            lines.append(f"{variant} before its first step")
    raise TrainingStopped(
        "SIGTERM during training: " + "; ".join(lines) + " (a new quickstart trains afresh)", signal.SIGTERM
    )


def _progress(variant: str, config) -> str:
    """`variant step/steps (loss L)` from the run's metrics.jsonl (the workers draw no progress bar)."""
    from morphformer.train.trainer import METRICS_FILE

    path = Path(config.run_dir) / METRICS_FILE
    lines = path.read_text().splitlines() if path.is_file() else []
    if not lines:
        return f"{variant} starting"
    last = json.loads(lines[-1])
    return f"{variant} {last['step']}/{config.steps} (loss {last['loss']:.3f})"


def _evaluate(plan: QuickstartPlan, variant: str, run_dir: Path, out: Path, log: _Log):
    """Final evaluation (plan.trials) and the learning-curve points (plan.curve_trials each)
    -> (final TaskResults, [(step, TaskResults)] for the learning curves)."""
    from morphformer.evaluate.periodic import evaluate_checkpoint
    from morphformer.evaluate.rollout import RolloutConfig
    from morphformer.train.checkpoint import list_checkpoints

    checkpoints = list_checkpoints(run_dir)
    curve = []
    for checkpoint in checkpoints[:-1][-plan.curve_points :] if plan.curve_points else []:
        config = RolloutConfig(
            trials=plan.curve_trials,
            replan_steps=plan.replan_steps,
            num_envs=plan.num_envs,
            workers=plan.workers,
            max_steps=plan.max_steps,
        )
        results = evaluate_checkpoint(checkpoint, conditions(), config)
        curve.append((_step_of(checkpoint), results))
        log(f"evaluate {variant} @ step {curve[-1][0]}: {_sr_line(results)}")
    start = time.perf_counter()
    config = RolloutConfig(
        trials=plan.trials,
        replan_steps=plan.replan_steps,
        num_envs=plan.num_envs,
        workers=plan.workers,
        max_steps=plan.max_steps,
        videos=1,
        video_dir=out / "videos" / variant,
    )
    results = evaluate_checkpoint(checkpoints[-1], conditions(), config)
    for result in results.values():
        result.save(out / "trials" / variant)
    curve.append((_step_of(checkpoints[-1]), results))
    log(
        f"evaluate {variant} @ step {curve[-1][0]} ({plan.trials} trials/task, {time.perf_counter() - start:.0f} s): {_sr_line(results)}"
    )
    return results, curve


def _step_of(checkpoint: Path) -> int:
    return int(checkpoint.name.removeprefix("step_"))


def _sr_line(results) -> str:
    return ", ".join(f"{e}/{t} {100 * r.rate.sr:.0f}% ± {100 * r.rate.half_width:.0f}" for (e, t), r in results.items())


def _curves(curves, metric: str) -> dict:
    """Per variant [(step, {condition: SuccessRate})] of `metric`: "rate" (SR) or "lift_rate" (lifted)."""
    return {
        variant: [(step, {c: getattr(r, metric) for c, r in rows.items()}) for step, rows in curve]
        for variant, curve in curves.items()
    }


def _check_output(out: Path, overwrite: bool) -> None:
    """A finished report (its summary.json) is replaced only with --overwrite; then its run is cleared
    (collected data that fits the plan is kept and reused)."""
    if not (out / "summary.json").is_file():
        return
    if not overwrite:
        raise ConfigError(
            f"{out} holds a finished quickstart report (summary.json); pass --overwrite to replace it or choose another --out"
        )
    for name in ("checkpoints", "trials", "videos", "summary.json"):
        path = out / name
        shutil.rmtree(path) if path.is_dir() else path.unlink(missing_ok=True)


def run(args: argparse.Namespace) -> int:
    from morphformer.evaluate.commands import results_summary
    from morphformer.evaluate.report import bar_chart, latex_table, learning_curves, report_markdown, success_rates

    plan = SMOKE if args.smoke else FULL
    out: Path = args.out or DEFAULT_OUT[plan.name]
    _check_output(out, args.overwrite)
    log = _Log(out / "logs" / "quickstart.log")
    log(plan.describe())
    stage_seconds: dict[str, float] = {}

    start = time.perf_counter()
    roots = _collect(plan, out, log)
    stage_seconds["collect"] = time.perf_counter() - start

    start = time.perf_counter()
    configs = {variant: train_config(plan, variant, roots, out) for variant in VARIANTS}
    run_dirs = _train_all(configs, plan.train_processes, log)
    stage_seconds["train"] = time.perf_counter() - start

    start = time.perf_counter()
    results, curves = {}, {}
    for variant in VARIANTS:
        results[variant], curves[variant] = _evaluate(plan, variant, run_dirs[variant], out, log)
    stage_seconds["evaluate"] = time.perf_counter() - start

    table = success_rates(results)
    markdown = report_markdown(results)
    (out / "table.md").write_text(markdown)
    (out / "table.tex").write_text(latex_table(table))
    bar_chart(table, out / "sr_bar.png")
    learning_curves(_curves(curves, "rate"), out / "learning_curves.png")
    learning_curves(_curves(curves, "lift_rate"), out / "lift_curves.png", metric="lifted")  # moves while SR stays at 0
    total = time.perf_counter() - log.start
    summary = {
        "plan": plan.name,
        "report": str(out),
        "seconds": round(total, 1),
        "stage_seconds": {k: round(v, 1) for k, v in stage_seconds.items()},
        "estimated_seconds": {k: round(v, 1) for k, v in plan.estimate().items()},
        "variants": {
            variant: {f"{e}/{t}": r.summary() for (e, t), r in rows.items()} for variant, rows in results.items()
        },
        "macro_sr": {variant: results_summary(rows)["macro_sr"] for variant, rows in results.items()},
        "learning_curves": {  # per point: SR, and the share of trials that lifted the object
            variant: [
                {
                    "step": step,
                    **{f"{e}/{t}": r.rate.sr for (e, t), r in rows.items()},
                    "lifted": {f"{e}/{t}": r.lift_rate.sr for (e, t), r in rows.items()},
                }
                for step, rows in curve
            ]
            for variant, curve in curves.items()
        },
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print()
    print(markdown)
    log(
        f"done in {total / 60:.1f} min (collect {stage_seconds['collect']:.0f} s, train {stage_seconds['train']:.0f} s, "
        f"evaluate {stage_seconds['evaluate']:.0f} s); report in {out}"
    )
    if args.json:
        print(json.dumps({key: summary[key] for key in ("report", "seconds", "variants", "macro_sr")}))
    sys.stdout.flush()
    return 0
