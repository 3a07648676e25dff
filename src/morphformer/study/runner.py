"""`morphformer study run NAME`: every condition of a study, trained and evaluated the same way,
resumable at every level (docs/design/study.md).

One job = one condition at one training seed; jobs run seed by seed (every condition at seed 0
first, so a whole first-seed table exists early). A job:
1. is skipped when its summary.json is there for this many trials;
2. collects the datasets it trains on, shared by the study under `<work>/data/`, unless they are
   there already (made the same way, with exactly the budget's demonstrations);
3. trains into `<work>/<condition>/seed_<k>/` (the trainer resumes from the last checkpoint there),
   unless its trials are all recorded already; a zero-shot job (`Condition.demos == 0`) trains 0
   steps: its base saved untrained as step 0, with the statistics of the robots the base never saw;
4. runs the trials that trials.csv does not hold, in fixed blocks of seeds, rewriting trials.csv
   after each block; then writes summary.json from trials.csv.
Killed at any point, the same command continues where the last complete file left off.
Where trainings and blocks run is an `Executor`'s choice: this machine's processes (`LocalExecutor`)
or Ray (study/ray_backend.py); the files, and so the results, are the same.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import multiprocessing
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from morphformer.errors import SimError, StudyError
from morphformer.evaluate.rollout import Condition as Task
from morphformer.evaluate.rollout import RolloutConfig, TrialResult
from morphformer.files import write_atomic
from morphformer.study import results
from morphformer.study.definitions import Condition, Evaluation, Study
from morphformer.study.progress import StudyProgress, format_duration

if TYPE_CHECKING:  # train/ pulls in torch; `study list` and the planning need only its configs, imported late
    from morphformer.train.config import TrainConfig

Block = tuple[int, Task, tuple[int, ...]]  # (checkpoint step, task, trial seeds)


@dataclass(frozen=True)
class Costs:
    """Seconds of the whole 2-core machine per unit, measured on the AMD EPYC VM (tiny model, batch
    32, state track): the 80k sim_base (Full-FT, 2 threads, 2026-12-22); AP-FT as the studies run it,
    one 2-thread process (16k steps in 15-19 min, droid_variants_apft and multi_embodiment_apft,
    2026-12-24); trials on 2 workers. Estimates only; the running study measures its own."""

    per_episode: float = 0.7  # one expert demonstration collected, 2 worker processes
    per_train_step: float = 0.085  # Full-FT
    per_apft_train_step: float = 0.06  # AP-FT: no backward pass through the frozen prefix
    per_trial: float = 0.18  # one evaluation trial, its share of batched inference included


COSTS = Costs()


@dataclass(frozen=True)
class RunOptions:
    out: Path  # results: small files, committed
    work: Path  # datasets and checkpoints, git-ignored
    seeds: int  # training seeds 0 .. seeds-1
    trials: int  # trials per task at the final step
    workers: int = 1  # processes for collection and evaluation
    allow_uncalibrated: bool = False
    conditions: tuple[str, ...] = ()  # only these (e.g. the baseline alone, to calibrate the budget); () = all


@dataclass(frozen=True)
class Job:
    """One condition at one training seed."""

    study: Study
    condition: Condition
    seed: int
    config: TrainConfig
    tasks: tuple[Task, ...]  # trained on and evaluated on
    points: tuple[tuple[int, int], ...]  # (checkpoint step, trials per task); the last is the final step
    results_dir: Path

    @property
    def label(self) -> str:
        return f"{self.condition.name} seed {self.seed}"

    def made_with(self) -> dict:
        """condition.json: the resolved training config without paths, how its data was made, how it is evaluated."""
        train = self.config.to_dict()
        train.pop("output_dir")
        for spec in train["datasets"]:
            spec.pop("root")
        if self.study.base is not None and not self.condition.from_scratch:
            train["init_weights"] = base_label(self.study, self.condition, self.seed)  # not where this machine keeps it
        evaluate_only = {"evaluate_only": "the base checkpoint, untrained (0 demonstrations, 0 steps)"}
        return {
            "study": self.study.name,
            "condition": self.condition.name,
            "seed": self.seed,
            "train": train,
            "data": {f"{e}/{t}": dataclasses.asdict(need) for (e, t), need in data_needs([self]).items()},
            "evaluation": dataclasses.asdict(self.study.evaluation),
            "steps": [step for step, _ in self.points],
            **(evaluate_only if self.condition.evaluate_only else {}),
        }


@dataclass(frozen=True)
class DataNeed:
    """How a task's demonstrations must be recorded for the jobs that train on it."""

    demos: int
    obs_mode: str
    action_mode: str  # COMMAND_MODE of the binding's action space (data/actions.py)
    action_noise: float  # the rig's DART noise, rad


# ---- planning ------------------------------------------------------------------------------


def task_of(spec) -> Task:
    """(embodiment, task) of a sim preset's dataset (`local/<embodiment>_<task>`, train/presets.py)."""
    from morphformer.sim.tasks import get_task

    task = spec.repo_id.removeprefix(f"local/{spec.embodiment}_")
    try:
        get_task(spec.embodiment, task)
    except SimError:
        raise StudyError(
            f"dataset {spec.repo_id}: studies train on the sim presets' datasets (local/<embodiment>_<task>); {task!r} is no sim task"
        ) from None
    return spec.embodiment, task


def demo_share(study: Study, condition: Condition) -> float:
    """The share of each task's `budget.demos` the condition trains on: its `demos` (all of them for a
    zero-shot row, which reads them for its statistics only), else the budget's `subset`."""
    if condition.demos is None:
        return study.budget.subset
    return condition.demos / study.budget.demos if condition.demos else 1.0


def evaluated_steps(study: Study, condition: Condition) -> tuple[int, ...]:
    """The checkpoint steps a condition is evaluated at: the budget's curve, or step 0 alone for a zero-shot row."""
    return (0,) if condition.evaluate_only else study.budget.curve_steps()


def train_config(study: Study, condition: Condition, seed: int, work: Path) -> TrainConfig:
    """The condition's preset with the study's and its own overrides, on the datasets under
    `<work>/data/`, sized by the study's budget."""
    from morphformer.train.config import with_overrides
    from morphformer.train.presets import PRESETS

    if condition.preset not in PRESETS:
        raise StudyError(
            f"study {study.name}, condition {condition.name}: unknown preset {condition.preset!r} (`morphformer train --list`)"
        )
    preset = PRESETS[condition.preset]
    chosen = [(spec, task_of(spec)) for spec in preset.datasets]
    if condition.train_tasks:
        chosen = [(spec, task) for spec, task in chosen if task[1] in condition.train_tasks]
        if {t for _, (_, t) in chosen} != set(condition.train_tasks):
            raise StudyError(
                f"condition {condition.name}: not every one of train_tasks {condition.train_tasks} is a task of {condition.preset}"
            )
    for spec, _ in chosen:
        if spec.env_state_key is None:
            raise StudyError(
                f"condition {condition.name}: {condition.preset} reads cameras; studies run the state track (sim_* presets)"
            )
    budget, steps = study.budget, evaluated_steps(study, condition)[-1]
    share = demo_share(study, condition)
    subset = dict(episode_fraction=share) if share < 1 else {}
    datasets = tuple(
        dataclasses.replace(spec, root=str(Path(work) / "data" / f"{e}_{t}"), **subset) for spec, (e, t) in chosen
    )
    config = with_overrides(preset.replace(datasets=datasets), [*study.overrides, *condition.overrides])
    # A share of the demos (the budget's or a condition's own) is the seed's draw, the same for every
    # condition of this seed index.
    config = config.replace(
        datasets=tuple(
            dataclasses.replace(d, episode_seed=seed) if d.episode_fraction < 1 else d for d in config.datasets
        )
    )
    if study.base is not None and not condition.from_scratch:
        config = config.replace(init_weights=str(base_run_dir(study, condition, seed, work)))
    curves = len(evaluated_steps(study, condition)) > 1
    return config.replace(
        name=f"study/{study.name}/{condition.name}",
        seed=seed,
        steps=steps,
        warmup_steps=min(config.warmup_steps, steps // 10),
        # curves: a checkpoint at every evaluated step, all kept; else one kept, saved often enough to resume
        save_interval=steps // budget.curve_points if curves else max(1, steps // 10),
        keep_checkpoints=0 if curves else 1,
        log_interval=max(1, min(config.log_interval, steps // 100)),
        output_dir=str(Path(work) / condition.name / f"seed_{seed}"),
    )


def base_run(study: Study, condition: Condition, seed: int) -> tuple[Study, str, int]:
    """(base study, its condition, its seed) that `condition` at training `seed` fine-tunes from: the
    condition's `base_condition` (default the base's reference), base seed `seed % base.seeds`."""
    from morphformer.study.definitions import get_study

    base = get_study(study.base)
    chain = [study.name, base.name]
    while (above := get_study(chain[-1]).base) is not None:  # a base may have its own base, but no cycle
        if above in chain:
            raise StudyError(f"study {study.name}: its bases form a cycle ({' -> '.join([*chain, above])})")
        chain.append(above)
    name = condition.base_condition or base.reference.name
    if name not in {c.name for c in base.conditions}:
        known = ", ".join(c.name for c in base.conditions)
        raise StudyError(
            f"study {study.name}, condition {condition.name}: base_condition {name!r} is no condition of {base.name} ({known})"
        )
    return base, name, seed % base.seeds


def base_label(study: Study, condition: Condition, seed: int) -> str:
    """The base run by name, as condition.json records it: "study B" where B is one run (as before
    bases had several, so sim_base's studies keep their files), else "study B <condition> seed <k>"."""
    base, name, base_seed = base_run(study, condition, seed)
    if len(base.conditions) == 1 and base.seeds == 1:
        return f"study {base.name}"
    return f"study {base.name} {name} seed {base_seed}"


def base_run_dir(study: Study, condition: Condition, seed: int, work: Path) -> Path:
    """The run folder `condition` at `seed` fine-tunes from, in the base's work folder beside `work`."""
    base, name, base_seed = base_run(study, condition, seed)
    return Path(work).parent / base.name / name / f"seed_{base_seed}"


def base_options(study: Study, options: RunOptions) -> tuple[Study, RunOptions]:
    """The base study a `base=` study fine-tunes from and the runs of it that `options` need (the
    base conditions of the chosen conditions that do not start from scratch, its seeds up to
    `options.seeds`), with its folders beside the study's own (`<out>/../<base>`, `<work>/../<base>`):
    one base shared by every study, condition and seed. No condition: nothing of the base is needed."""
    chosen = [c for c in study.conditions if not options.conditions or c.name in options.conditions]
    needed = tuple(dict.fromkeys(base_run(study, c, 0)[1] for c in chosen if not c.from_scratch))
    base = base_run(study, study.reference, 0)[0]
    out, work = Path(options.out).parent / base.name, Path(options.work).parent / base.name
    seeds = min(base.seeds, options.seeds)
    return base, RunOptions(out, work, seeds, base.budget.trials, options.workers, options.allow_uncalibrated, needed)


def plan(study: Study, options: RunOptions) -> list[Job]:
    """Every (condition, seed) job, seed by seed."""
    unknown = set(options.conditions) - {c.name for c in study.conditions}
    if unknown:
        known = ", ".join(c.name for c in study.conditions)
        raise StudyError(f"study {study.name} has no condition {', '.join(sorted(unknown))}; its conditions: {known}")
    curve_trials = min(study.budget.curve_trials, options.trials)
    jobs = []
    for seed in range(options.seeds):
        for condition in (c for c in study.conditions if not options.conditions or c.name in options.conditions):
            steps = evaluated_steps(study, condition)
            points = tuple((step, curve_trials) for step in steps[:-1]) + ((steps[-1], options.trials),)
            config = train_config(study, condition, seed, options.work)
            tasks = tuple(task_of(spec) for spec in config.datasets)
            jobs.append(
                Job(study, condition, seed, config, tasks, points, results.seed_dir(options.out, condition.name, seed))
            )
    return jobs


def data_needs(jobs: Sequence[Job]) -> dict[Task, DataNeed]:
    """One dataset per task; two jobs that need it recorded differently cannot share the study's folder."""
    from morphformer.data.actions import COMMAND_MODE
    from morphformer.sim.derive import action_noise

    needs: dict[Task, DataNeed] = {}
    for job in jobs:
        for spec, task in zip(job.config.datasets, job.tasks, strict=True):
            need = DataNeed(job.study.budget.demos, "state", COMMAND_MODE[spec.action_space], action_noise(task[0]))
            if needs.setdefault(task, need) != need:
                raise StudyError(
                    f"study {job.study.name}: {task[0]}/{task[1]} is needed as {needs[task]} and as {need}; split the study"
                )
    return needs


def train_step_seconds(job: Job, costs: Costs = COSTS) -> float:
    return costs.per_apft_train_step if job.config.finetune == "apft" else costs.per_train_step


def estimate(study: Study, seeds: int, trials: int, costs: Costs = COSTS) -> dict[str, float]:
    """Seconds per stage of the whole study (nothing done yet), from the unit costs."""
    jobs = plan(study, RunOptions(Path("results"), Path("runs"), seeds, trials))
    return {
        "collect": costs.per_episode * study.budget.demos * len(data_needs(jobs)),
        "train": sum(job.config.steps * train_step_seconds(job, costs) for job in jobs),
        "evaluate": costs.per_trial * sum(n * len(job.tasks) for job in jobs for _, n in job.points),
    }


def seconds_left(jobs: Sequence[Job], remaining: Sequence[Mapping[str, int]], costs: Costs = COSTS) -> dict[str, float]:
    """Seconds of training and of trials the jobs' `remaining` units take, from the unit costs."""
    return {
        "train": sum(train_step_seconds(job, costs) * r["train"] for job, r in zip(jobs, remaining, strict=True)),
        "trial": costs.per_trial * sum(r["trial"] for r in remaining),
    }


# ---- data ------------------------------------------------------------------------------------


def _dataset_ready(root: Path, need: DataNeed) -> bool:
    from morphformer.data.dataset import recorded_sidecar
    from morphformer.sim import collect

    made = recorded_sidecar(root)
    if not made:
        return False
    seeds = made.get("seeds") or ()
    return (
        len(seeds) == need.demos
        and min(seeds) >= collect.DEMO_SEED
        and made.get("obs_mode") == need.obs_mode
        and made.get("action_mode") == need.action_mode
        and made.get("action_noise") == need.action_noise
    )


def collect_datasets(needs: dict[Task, DataNeed], work: Path, workers: int, log: Callable[[str], None]) -> None:
    """`collect` (in-process) for each task whose dataset is not there as needed."""
    from morphformer.sim import collect

    for (embodiment, task), need in needs.items():
        root = Path(work) / "data" / f"{embodiment}_{task}"
        if _dataset_ready(root, need):
            continue
        config = collect.CollectConfig(
            embodiment,
            task,
            need.demos,
            root,
            workers=workers,
            obs_mode=need.obs_mode,
            action_mode=need.action_mode,
            action_noise=need.action_noise,
            repo_id=f"local/{embodiment}_{task}",
            overwrite=True,
        )
        start = time.perf_counter()
        if collect.collect(config).short:
            raise StudyError(
                f"collect {embodiment}/{task}: the expert fell short of {need.demos} demonstrations (see above)"
            )
        log(
            f"collected {embodiment}/{task}: {need.demos} demonstrations in {time.perf_counter() - start:.0f} s -> {root}"
        )


# ---- training --------------------------------------------------------------------------------


def _trained_steps(run_dir: Path) -> int | None:
    """The step of the run's last checkpoint; None before the first (a zero-shot run's is step 0)."""
    from morphformer.train.checkpoint import list_checkpoints

    found = list_checkpoints(run_dir)
    return int(found[-1].name.removeprefix("step_")) if found else None


def needs_training(job: Job) -> bool:
    """No checkpoint at the job's last step yet (for a zero-shot job: its step 0, written untrained)."""
    trained = _trained_steps(job.config.run_dir)
    return trained is None or trained < job.config.steps


def _logged_step(run_dir: Path) -> int:
    """The last step in the run's metrics.jsonl (0 before the first log line)."""
    from morphformer.train.trainer import METRICS_FILE

    path = Path(run_dir) / METRICS_FILE
    lines = path.read_text().splitlines() if path.is_file() else []
    return int(json.loads(lines[-1])["step"]) if lines else 0


def train_job(job: Job) -> None:
    from morphformer.train.trainer import train

    train(job.config, resume=True, show_progress=False)


# ---- evaluation ------------------------------------------------------------------------------


def blocks_to_run(job: Job, done: dict[results.TrialKey, TrialResult]) -> list[Block]:
    """The blocks of `block` consecutive seeds (0, 1, ... per task and step) with a trial missing;
    a block whose trials are all recorded is never run again."""
    size = job.study.evaluation.block
    todo = []
    for step, trials in job.points:
        for task in job.tasks:
            for start in range(0, trials, size):
                seeds = tuple(s for s in range(start, min(start + size, trials)) if (step, *task, s) not in done)
                if seeds:
                    todo.append((step, task, seeds))
    return todo


@functools.lru_cache(maxsize=2)
def _policy(checkpoint: str, embodiment: str):
    from morphformer.policy import load_policy

    return load_policy(checkpoint, embodiment=embodiment)


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """One torch thread while trials run, in every process alike: results then do not depend on
    --workers (and training after it gets its threads back)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def run_block(checkpoint: str, task: Task, seeds: tuple[int, ...], evaluation: Evaluation) -> list[TrialResult]:
    """One block of trials (a worker process's job; picklable arguments)."""
    from morphformer.evaluate.rollout import trials_in_process

    config = RolloutConfig(
        trials=len(seeds),
        base_seed=seeds[0],
        replan_steps=evaluation.replan_steps,
        num_envs=evaluation.num_envs,
        max_steps=evaluation.max_steps,
    )
    with one_thread():
        return trials_in_process(_policy(checkpoint, task[0]), task, seeds, config)


def block_args(job: Job, block: Block) -> tuple[str, Task, tuple[int, ...], Evaluation]:
    """`run_block`'s arguments for one of the job's blocks."""
    from morphformer.train.checkpoint import step_dir

    step, task, seeds = block
    return str(step_dir(job.config.run_dir, step)), task, seeds, job.study.evaluation


def evaluate_blocks(
    job: Job, blocks: list[Block], workers: int, on_block: Callable[[Block, list[TrialResult]], None]
) -> None:
    """Runs `blocks`, calling `on_block` in this process as each finishes (in any order with workers > 1)."""
    if workers == 1:
        for block in blocks:
            on_block(block, run_block(*block_args(job, block)))
        return
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
    try:
        pending = {pool.submit(run_block, *block_args(job, block)): block for block in blocks}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                on_block(pending.pop(future), future.result())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


# ---- where the work runs ---------------------------------------------------------------------


class Executor(Protocol):
    """Where a study's trainings and blocks of trials run: this machine's processes (`LocalExecutor`)
    or a Ray cluster (study/ray_backend.py). Results do not depend on which."""

    def run_jobs(self, run: Callable[[int], None], indices: Sequence[int]) -> None:
        """Calls `run(i)` for every job index (one after another, or several at once)."""

    def train(self, job: Job) -> None: ...

    def evaluate(self, job: Job, blocks: list[Block], on_block: Callable[[Block, list[TrialResult]], None]) -> None:
        """Runs `blocks`, calling `on_block` in this process as each finishes, in any order."""


@dataclass(frozen=True)
class LocalExecutor:
    """Jobs one after another; training in this process, trials in `workers` processes."""

    workers: int = 1

    def run_jobs(self, run: Callable[[int], None], indices: Sequence[int]) -> None:
        for i in indices:
            run(i)

    def train(self, job: Job) -> None:
        train_job(job)

    def evaluate(self, job: Job, blocks: list[Block], on_block: Callable[[Block, list[TrialResult]], None]) -> None:
        evaluate_blocks(job, blocks, self.workers, on_block)


# ---- one job, the whole study ---------------------------------------------------------------


def _summary_header(job: Job) -> dict:
    return {
        "study": job.study.name,
        "condition": job.condition.name,
        "label": job.condition.label,
        "seed": job.seed,
        "trials": job.points[-1][1],
        "curve_trials": job.points[0][1] if len(job.points) > 1 else None,
        "budget_calibrated": job.study.budget.calibrated,
        "machine": results.machine(),
    }


def is_finished(job: Job) -> bool:
    path = job.results_dir / results.SUMMARY_FILE
    if not path.is_file():
        return False
    summary = results.read_summary(path)
    header = _summary_header(job)
    return all(summary.get(key) == header[key] for key in ("trials", "curve_trials"))


def is_base(study: Study) -> bool:
    """Another study fine-tunes from this one's weights."""
    from morphformer.study.definitions import STUDIES

    return any(other.base == study.name for other in STUDIES.values())


def weights_missing(job: Job) -> bool:
    """A base run whose results are recorded but whose weights are not on this machine (a fresh
    clone: checkpoints live in the git-ignored work folder): the studies on it need them retrained."""
    return is_base(job.study) and is_finished(job) and needs_training(job)


def is_ready(job: Job) -> bool:
    return is_finished(job) and not weights_missing(job)


def remaining_units(job: Job) -> dict[str, int]:
    """Training steps and trials an unfinished job has left, from its files."""
    blocks = blocks_to_run(job, results.read_trials(job.results_dir / results.TRIALS_FILE))
    retrain = bool(blocks) or weights_missing(job)
    steps = job.config.steps - (_trained_steps(job.config.run_dir) or 0) if retrain else 0
    return {"train": max(0, steps), "trial": sum(len(seeds) for _, _, seeds in blocks)}


def _copy_step(source: Path, target: Path) -> None:
    """A checkpoint step folder copied whole: into `<target>.tmp`, then renamed, so `list_checkpoints`
    never lists a half-copied one."""
    import shutil

    from morphformer.train.checkpoint import TMP_SUFFIX

    tmp = target.with_name(target.name + TMP_SUFFIX)
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(source, tmp)
    tmp.rename(target)


def ship_checkpoint(job: Job) -> Path | None:
    """Mirrors a base run's latest checkpoint into `<results>/checkpoints/step_N/` (the one shipped
    before removed once the copy is whole): the results travel with the code, so a fresh clone starts
    the studies on the base from it, or resumes the base's training there, instead of from scratch."""
    import shutil

    from morphformer.train.checkpoint import list_checkpoints

    found = list_checkpoints(job.config.run_dir)
    if not found:
        return None
    target = job.results_dir / "checkpoints" / found[-1].name
    if not target.is_dir():
        _copy_step(found[-1], target)
    for old in list_checkpoints(job.results_dir):
        if old != target:
            shutil.rmtree(old)
    return target


def restore_checkpoint(job: Job, log: Callable[[str], None]) -> None:
    """A base run with no checkpoint here starts from its shipped one (`ship_checkpoint`)."""
    from morphformer.train.checkpoint import list_checkpoints

    shipped = list_checkpoints(job.results_dir)
    if not shipped or list_checkpoints(job.config.run_dir):
        return
    _copy_step(shipped[-1], Path(job.config.run_dir) / "checkpoints" / shipped[-1].name)
    log(f"{job.label}: its checkpoint {shipped[-1].name} restored from {shipped[-1]}")


def _train(job: Job, index: int, executor: Executor, progress: StudyProgress, log: Callable[[str], None]) -> None:
    run_dir = job.config.run_dir
    start, first = time.perf_counter(), _trained_steps(run_dir) or 0
    what = f"training {job.config.steps} steps" if job.config.steps else "the base saved untrained (zero-shot)"
    log(f"{job.label}: {what}" + (f", resuming at step {first}" if first else "") + f" ({run_dir})")
    try:
        with progress.stage(index, "train", lambda: _logged_step(run_dir) - first):
            executor.train(job)
    finally:  # also when stopped: a base's progress travels with its results
        if is_base(job.study) and (shipped := ship_checkpoint(job)):
            log(f"{job.label}: its latest checkpoint shipped to {shipped} (commit it with the results)")
    log(f"{job.label}: trained in {format_duration(time.perf_counter() - start)}")


def run_job(job: Job, index: int, executor: Executor, progress: StudyProgress, log: Callable[[str], None]) -> None:
    csv_path = job.results_dir / results.TRIALS_FILE
    results.check_condition(job.results_dir / results.CONDITION_FILE, job.made_with())
    done = results.read_trials(csv_path)
    if weights_missing(job):  # its files stay as recorded; rebuilt.json says whether the weights are the same
        log(
            f"{job.label}: its trials are recorded ({job.results_dir}) but its weights are not here: retraining them "
            f"for the studies that fine-tune from it, then re-running its final trials against the recorded ones"
        )
        _train(job, index, executor, progress, log)
        check_rebuild(job, done, executor, log)
        progress.finish(index)
        return
    blocks = blocks_to_run(job, done)
    if blocks:
        if needs_training(job):
            _train(job, index, executor, progress, log)
        start, count = time.perf_counter(), [0]

        def on_block(block: Block, trials: list[TrialResult]) -> None:
            step, task, _ = block
            done.update({(step, *task, trial.seed): trial for trial in trials})
            results.write_trials(csv_path, done)
            count[0] += len(trials)

        total = sum(len(seeds) for _, _, seeds in blocks)
        log(f"{job.label}: {total} trials to run" + (f" ({len(done)} recorded already)" if done else ""))
        with progress.stage(index, "trial", lambda: count[0]):
            executor.evaluate(job, blocks, on_block)
        log(f"{job.label}: {total} trials in {format_duration(time.perf_counter() - start)}")
    replan = job.study.evaluation.replan_steps
    points = [
        (step, {t: results.task_results(done, step, t, range(n), replan) for t in job.tasks}) for step, n in job.points
    ]
    results.write_summary(job.results_dir / results.SUMMARY_FILE, _summary_header(job), points)
    progress.finish(index)
    final = ", ".join(
        f"{e}/{t} {100 * r.rate.sr:.1f} % ± {100 * r.rate.half_width:.1f}" for (e, t), r in points[-1][1].items()
    )
    log(f"{job.label}: finished -> {job.results_dir}: {final}")


REBUILD_FILE = "rebuilt.json"


def check_rebuild(job: Job, recorded: dict[results.TrialKey, TrialResult], executor: Executor, log) -> None:
    """Re-runs the final step's trials of retrained weights and compares them, trial for trial, with
    the recorded ones; writes `rebuilt.json`. The same build on the same machine gives the same
    trials; another CPU or library build retrains a different base (docs/design/study.md)."""
    step = job.points[-1][0]
    again: dict[results.TrialKey, TrialResult] = {}

    def on_block(block: Block, found: list[TrialResult]) -> None:
        again.update({(block[0], *block[1], trial.seed): trial for trial in found})

    executor.evaluate(job, [block for block in blocks_to_run(job, {}) if block[0] == step], on_block)
    differ = sorted(key for key, trial in again.items() if recorded[key].success != trial.success)
    report = {
        "step": step,
        "machine": results.machine(),
        "recorded_machine": results.read_summary(job.results_dir / results.SUMMARY_FILE).get("machine"),
        "trials": len(again),
        "same_success": len(again) - len(differ),
        "identical": sum(recorded[key] == trial for key, trial in again.items()),  # steps and distances too
        "recorded_successes": sum(recorded[key].success for key in again),
        "retrained_successes": sum(trial.success for trial in again.values()),
        "differing": [list(key) for key in differ],
    }
    write_atomic(job.results_dir / REBUILD_FILE, json.dumps(report, indent=1) + "\n")
    verdict = (
        "the same weights as recorded"
        if report["identical"] == len(again)
        else "NOT the recorded base: studies fine-tuned from it here start from another base than its results describe"
    )
    log(
        f"{job.label}: retrained weights at step {step}: {report['identical']} of {len(again)} trials as recorded "
        f"({report['retrained_successes']} vs {report['recorded_successes']} successes): {verdict} -> {job.results_dir / REBUILD_FILE}"
    )


def refuse_another_base(study: Study, base_job: Job) -> None:
    """A base retrained here that is not the recorded one (`rebuilt.json`) would mix two bases in one
    study's results: refused, with the way out."""
    path = base_job.results_dir / REBUILD_FILE
    if not path.is_file():
        return
    check = json.loads(path.read_text())
    if check["identical"] < check["trials"]:
        recorded = check.get("recorded_machine") or {}
        raise StudyError(
            f"study {study.name}: its base {base_job.study.name} ({base_job.label}) was retrained here and is not the base its "
            f"results record: {check['identical']} of {check['trials']} final trials identical ({path}). Its results and every "
            f"study's on it were made with the other weights (on {recorded.get('cpu')}, torch {recorded.get('torch')}, "
            f"mujoco {recorded.get('mujoco')}); move {base_job.results_dir.parent.parent} and those studies' results aside to "
            f"record them anew here, or run on that machine and build"
        )


def check_budget(study: Study, options: RunOptions) -> None:
    if not study.budget.calibrated and not options.allow_uncalibrated:
        raise StudyError(
            f"study {study.name}: its budget is not calibrated yet ({study.budget.note or 'no note'}). A comparison on a regime "
            f"that is still being tuned measures nothing; choose the budget on the baseline alone (docs/design/study.md) and set "
            f"calibrated=True in study/definitions.py, or pass --allow-uncalibrated to run it anyway (pipeline checks only)"
        )


def run_study(
    study: Study,
    options: RunOptions,
    log: Callable[[str], None] = print,
    progress_stream=None,
    executor: Executor | None = None,
) -> list[Job]:
    """Runs every job that is not finished (on `executor`, default this machine's `options.workers`
    processes); returns the plan."""
    executor = executor or LocalExecutor(options.workers)
    check_budget(study, options)
    jobs = plan(study, options)
    for job in jobs:  # refuse mixing in results another configuration made, before any work
        path = job.results_dir / results.CONDITION_FILE
        if path.is_file():
            results.check_condition(path, job.made_with())
    if study.base is not None:
        base, base_runs = base_options(study, options)
        if base_runs.conditions and not all(is_ready(job) for job in plan(base, base_runs)):
            log(f"study {study.name} fine-tunes from {base.name}, which is not finished here: running it first")
            run_study(base, base_runs, log, progress_stream)
        for job in plan(base, base_runs):
            refuse_another_base(study, job)
    if is_base(study):
        for job in jobs:
            restore_checkpoint(job, log)
    whole = estimate(study, options.seeds, options.trials)
    todo = [i for i, job in enumerate(jobs) if not is_ready(job)]
    remaining = [remaining_units(job) if i in todo else {"train": 0, "trial": 0} for i, job in enumerate(jobs)]
    left = seconds_left(jobs, remaining)
    log(
        f"study {study.name}: {len(jobs) // options.seeds} conditions x {options.seeds} seed(s), {study.budget.demos} demos per task, "
        f"{study.budget.train_steps} steps, {options.trials} trials per task; all {len(study.conditions)} conditions at "
        f"{options.seeds} seed(s) take about {format_duration(sum(whole.values()))} on the 2-core machine (collect "
        f"{format_duration(whole['collect'])}, train {format_duration(whole['train'])}, evaluate {format_duration(whole['evaluate'])}); "
        f"{len(jobs) - len(todo)} of the {len(jobs)} runs asked for finished, about {format_duration(sum(left.values()))} left"
    )
    needs = data_needs(
        [jobs[i] for i in todo if (remaining[i]["trial"] or weights_missing(jobs[i])) and needs_training(jobs[i])]
    )
    collect_datasets(needs, options.work, options.workers, log)
    steps_left = sum(r["train"] for r in remaining)
    costs = {"train": left["train"] / steps_left if steps_left else COSTS.per_train_step, "trial": COSTS.per_trial}
    with StudyProgress(study.name, [job.label for job in jobs], remaining, costs, stream=progress_stream) as progress:
        executor.run_jobs(lambda i: run_job(jobs[i], i, executor, progress, log), todo)
    log(
        f"study {study.name}: all {len(jobs)} runs finished; results in {options.out} (commit them), "
        f"report with `morphformer study report {study.name}`"
    )
    return jobs


def timestamped(path: Path) -> Callable[[str], None]:
    """A log function: `[elapsed] message` on stdout and appended to `path` (made on the first line)."""
    start = time.perf_counter()

    def log(message: str) -> None:
        line = f"[{format_duration(time.perf_counter() - start):>7}] {message}"
        print(line, flush=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("a") as f:
            f.write(time.strftime("%Y-%m-%d %H:%M:%S ") + line + "\n")

    return log
