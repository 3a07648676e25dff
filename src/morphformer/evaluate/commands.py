"""`morphformer eval`: seeded simulation trials of a checkpoint; SR, Wilson 95 % CI, Δ,
time-to-success per task, macro SR over embodiments; per-trial CSV/JSON and a table under --out.

The trials run in the built-in tasks (`--task`) or in any gymnasium env (`--env MODULE:ENV_ID
--adapter FILE`, evaluate/gym_env.py); both write the same files, which `morphformer report` reads.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Collection
from pathlib import Path

from morphformer.cluster import add_ray_argument
from morphformer.errors import CheckpointError, ConfigError
from morphformer.evaluate.gym_env import EnvAdapter, GymEnvs, checkpoint_condition
from morphformer.evaluate.periodic import evaluate_checkpoint
from morphformer.evaluate.rollout import Condition, RolloutConfig, TaskResult, sim_env_factory


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--checkpoint", type=Path, required=True, help="checkpoint directory written by `morphformer train`"
    )
    parser.add_argument(
        "--task",
        action="append",
        default=None,
        help="built-in task id to evaluate (repeat or comma-separate for several; see `morphformer sim list`)",
    )
    parser.add_argument(
        "--env", default=None, help="a gymnasium env instead of --task: MODULE:ENV_ID (MODULE registers ENV_ID)"
    )
    parser.add_argument("--env-kwargs", default=None, help="keyword arguments of the --env, as a JSON object")
    parser.add_argument(
        "--adapter", type=Path, default=None, help="YAML/JSON adapter of the --env (docs/design/evaluation.md)"
    )
    parser.add_argument(
        "--embodiment",
        default=None,
        help="embodiment to run the task on (default: the one that has the task; with --env, the checkpoint's)",
    )
    parser.add_argument("--trials", type=int, default=300, help="seeded trials per task (paper: 300)")
    parser.add_argument("--seed", type=int, default=0, help="trial i uses seed SEED+i (sets the initial conditions)")
    parser.add_argument("--workers", type=int, default=1, help="processes (or Ray actors) splitting the trials")
    add_ray_argument(parser, "the --workers as actors (results equal a local run's with as many --workers)")
    parser.add_argument(
        "--num-envs", type=int, default=8, help="envs stepped together per process (one batched inference)"
    )
    parser.add_argument(
        "--replan-steps", type=int, default=8, help="actions of each chunk executed open-loop before replanning"
    )
    parser.add_argument(
        "--max-steps", type=int, default=None, help="cap on env steps per trial (default: the task's time limit)"
    )
    parser.add_argument(
        "--image-size",
        type=int,
        default=None,
        help="camera resolution to render (default: the model's input resolution)",
    )
    parser.add_argument("--videos", type=int, default=0, help="write GIFs of the first N trials of each task")
    parser.add_argument("--out", type=Path, default=None, help="results folder (default: CHECKPOINT/eval)")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def task_conditions(
    tasks: list[str], embodiment: str | None, trained_on: Collection[str] | None = ()
) -> list[Condition]:
    """(embodiment, task) pairs for the requested task ids, checked against the sim's registry. A task
    id several robots share (the UR5e and iiwa run the Panda's scenes) is the one of the robot the
    checkpoint was trained on (`trained_on`), unless --embodiment says; `trained_on=None` checks the
    ids only (before a checkpoint is read), any robot of a shared one standing for it."""
    from morphformer.sim.tasks import TASKS, get_task

    conditions = []
    for task in (t.strip() for item in tasks for t in item.split(",") if t.strip()):
        if embodiment is None:
            candidates = [e for e, t in TASKS if t == task]
            if trained_on is None or (len(candidates) > 1 and set(candidates) & set(trained_on)):
                candidates = [e for e in candidates if trained_on is None or e in trained_on][:1]
            if len(candidates) != 1:
                known = ", ".join(f"{e}/{t}" for e, t in TASKS)
                raise ConfigError(
                    f"--task {task!r}: expected one embodiment with this task, found {candidates or 'none'}; known tasks: {known}"
                )
            conditions.append((candidates[0], task))
        else:
            conditions.append((get_task(embodiment, task).embodiment, task))
    if not conditions:
        raise ConfigError("--task names no task; give a task id such as cube_in_bowl (`morphformer sim list`)")
    return conditions


def check_checkpoint(checkpoint_dir: Path) -> Path:
    """The step folder to evaluate (a run folder means its latest step), validated whole
    (train/checkpoint_check.py) before any env starts or anything is written."""
    if not checkpoint_dir.is_dir():
        raise CheckpointError(
            f"--checkpoint {checkpoint_dir} is not a directory; pass the folder `morphformer train` wrote"
        )
    from morphformer.train.checkpoint_check import validate_checkpoint

    return validate_checkpoint(checkpoint_dir).directory


def results_summary(results: dict[Condition, TaskResult]) -> dict:
    """JSON-ready per-task statistics plus the macro SR over embodiments."""
    from morphformer.evaluate.stats import macro_sr, pooled

    embodiments = dict.fromkeys(c[0] for c in results)
    per_embodiment = {e: pooled(r.rate for c, r in results.items() if c[0] == e) for e in embodiments}
    return {
        "tasks": [r.summary() for r in results.values()],
        "embodiments": {e: rate.to_dict() for e, rate in per_embodiment.items()},
        "macro_sr": macro_sr(per_embodiment),
    }


def describe(results: dict[Condition, TaskResult]) -> str:
    """Human-readable lines: one per task, then the macro SR."""
    lines = []
    for (embodiment, task), result in results.items():
        rate = result.rate
        time_text = "n/a" if rate.mean_time_to_success is None else f"{rate.mean_time_to_success:.2f} s"
        progress = ""
        if (reached := result.progress()) is not None:
            lifted, closest, start = reached
            progress = (
                f"; lifted in {lifted.successes}/{lifted.trials}, median closest approach to the target "
                f"{100 * closest:.1f} cm (from {100 * start:.1f} cm)"
            )
        lines.append(
            f"{embodiment}/{task}: SR {100 * rate.sr:.1f}% ± {100 * rate.half_width:.1f} "
            f"(Wilson 95% CI {100 * rate.ci_low:.1f}–{100 * rate.ci_high:.1f}; {rate.successes}/{rate.trials}), "
            f"mean time-to-success {time_text}{progress}"
        )
    lines.append(f"macro SR over embodiments: {100 * results_summary(results)['macro_sr']:.1f}%")
    return "\n".join(lines)


def env_source(args: argparse.Namespace, max_steps: int | None) -> GymEnvs | None:
    """The --env behind its --adapter (checked: it builds and its trials end), or None for --task."""
    if (args.env is None) == (args.task is None):
        raise ConfigError("give --task (built-in tasks) or --env MODULE:ENV_ID with --adapter FILE, not both")
    if args.env is None:
        if args.adapter or args.env_kwargs:
            raise ConfigError("--adapter and --env-kwargs go with --env, not with --task")
        return None
    if args.adapter is None:
        raise ConfigError(
            f"--env {args.env} needs --adapter FILE: how its observations and actions map to the policy's"
        )
    try:
        kwargs = json.loads(args.env_kwargs) if args.env_kwargs else {}
    except ValueError as err:
        raise ConfigError(f"--env-kwargs {args.env_kwargs!r}: not JSON ({err})") from None
    if not isinstance(kwargs, dict):
        raise ConfigError(f"--env-kwargs {args.env_kwargs!r}: give a JSON object, e.g. '{{\"render_mode\": null}}'")
    envs = GymEnvs(args.env, EnvAdapter.load(args.adapter), kwargs)
    envs.check(max_steps)
    return envs


def _evaluate_on_ray(
    address: str, checkpoint: Path, conditions: list[Condition], config: RolloutConfig
) -> dict[Condition, TaskResult]:
    from morphformer.cluster import ray_session

    with ray_session(address or None, log=lambda line: print(line, file=sys.stderr)):
        from morphformer.evaluate.ray_eval import evaluate_on_ray

        config = dataclasses.replace(
            config, video_dir=config.video_dir.resolve()
        )  # the actors' working folder is not ours
        return evaluate_on_ray(checkpoint, conditions, config)


def run(args: argparse.Namespace) -> int:
    from morphformer.evaluate.report import report_markdown
    from morphformer.model.configuration import variant_of
    from morphformer.train.checkpoint import saved_config

    start = time.perf_counter()
    envs = env_source(args, args.max_steps)
    if envs is None:  # the task ids, before the checkpoint is read
        task_conditions(args.task, args.embodiment, trained_on=None)
    config = RolloutConfig(
        trials=args.trials,
        base_seed=args.seed,
        replan_steps=args.replan_steps,
        num_envs=args.num_envs,
        workers=args.workers,
        max_steps=args.max_steps,
        videos=args.videos,
    )
    checkpoint = check_checkpoint(args.checkpoint)
    saved = saved_config(checkpoint)
    if envs is not None:
        conditions = [checkpoint_condition(envs, checkpoint, args.embodiment)]
    else:
        conditions = task_conditions(args.task, args.embodiment, [d.embodiment for d in saved.datasets])
    out = args.out or checkpoint / "eval"
    image_size = args.image_size or saved.model.vision.image_size
    config = dataclasses.replace(config, image_size=image_size, video_dir=out / "videos")
    if args.ray is None:
        results = evaluate_checkpoint(checkpoint, conditions, config, envs or sim_env_factory)
    elif envs is not None:
        raise ConfigError("--ray evaluates the built-in tasks; run --env evaluations with --workers")
    else:
        results = _evaluate_on_ray(args.ray, checkpoint, conditions, config)
    for result in results.values():
        result.save(out)
    # the table's row label: the paper's variant the morphology is, else the run's name
    variant = variant_of(saved.model.morphology) or saved.name
    summary = {
        **results_summary(results),
        "variant": variant,
        "checkpoint": str(checkpoint),
        "out": str(out),
        "image_size": image_size,
        "seconds": round(time.perf_counter() - start, 1),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "table.md").write_text(report_markdown({variant: results}))
    print(describe(results))
    print(f"per-trial results and table in {out}")
    if args.json:
        print(json.dumps(summary))
    return 0
