"""`morphformer study list | run NAME | report NAME | calibrate NAME | lesions (NAME | --checkpoint DIR)`: the paper's tables rerun on the CPU benchmark.

morphformer study list
morphformer study run droid_variants [--out results/droid_variants] [--work runs/study/droid_variants]
                                     [--seeds K] [--trials N] [--workers W] [--conditions A,B] [--allow-uncalibrated]
                                     [--ray [ADDRESS] [--ray-train-cpus C] [--ray-train-gpus G]]
morphformer study report droid_variants [--out results/droid_variants]
morphformer study calibrate droid_variants [--out results/droid_variants]
morphformer study lesions droid_variants [--conditions A,B] [--seeds K] [--trials 50] [--batches 16]
morphformer study lesions --checkpoint runs/lesion_demo [--task T] [--out DIR] [--max-steps N]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from morphformer.cluster import add_ray_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", required=True, metavar="{list,run,report,calibrate,lesions}")
    actions.add_parser("list", help="the studies, their conditions and estimated hours on this machine")
    run = actions.add_parser("run", help="train and evaluate every condition of a study (resumes where it stopped)")
    run.add_argument("name", help="a study of `morphformer study list`")
    run.add_argument(
        "--out", type=Path, default=None, help="results folder, small files to commit (default results/NAME)"
    )
    run.add_argument(
        "--work", type=Path, default=None, help="datasets and checkpoints, kept out of git (default runs/study/NAME)"
    )
    run.add_argument("--seeds", type=int, default=None, help="training seeds 0..K-1 (default: the study's)")
    run.add_argument(
        "--trials", type=int, default=None, help="trials per task at the final step (default: the study's budget)"
    )
    run.add_argument("--workers", type=int, default=1, help="processes for collection and evaluation (default 1)")
    run.add_argument(
        "--conditions",
        default=None,
        metavar="A,B",
        help="run only these conditions (e.g. baseline, to calibrate the budget); default all",
    )
    run.add_argument(
        "--allow-uncalibrated",
        action="store_true",
        help="run a study whose budget is not calibrated yet (to check the pipeline, not to compare)",
    )
    add_ray_argument(run, "every training and block of trials as a task (--work, --out: a path every node shares)")
    run.add_argument(
        "--ray-train-cpus",
        type=int,
        default=1,
        metavar="C",
        help="CPUs (torch threads) of each training task (default 1)",
    )
    run.add_argument(
        "--ray-train-gpus",
        type=float,
        default=None,
        metavar="G",
        help="GPUs of each training task (default 1 where the cluster has GPUs, else 0)",
    )
    report = actions.add_parser("report", help="write report.md, table.tex and the curves from a study's results")
    report.add_argument("name", help="a study of `morphformer study list`")
    report.add_argument("--out", type=Path, default=None, help="results folder (default results/NAME)")
    calibrate = actions.add_parser(
        "calibrate",
        help="the reference condition alone: plateau of its curve, ceiling, and the seeds an MDE of 7 points needs",
    )
    calibrate.add_argument("name", help="a study of `morphformer study list`")
    calibrate.add_argument("--out", type=Path, default=None, help="results folder (default results/NAME)")
    add_lesion_arguments(
        actions.add_parser(
            "lesions",
            help="take each morphology module out of trained checkpoints: flow loss ratio, paired SR, McNemar p",
        )
    )


def add_lesion_arguments(lesions: argparse.ArgumentParser) -> None:
    lesions.add_argument("name", nargs="?", help="a study: its morphology conditions' final checkpoints")
    lesions.add_argument("--checkpoint", type=Path, default=None, help="or one run or step folder (instead of NAME)")
    lesions.add_argument(
        "--task", action="append", default=None, help="with --checkpoint: tasks to run (default: its training tasks)"
    )
    lesions.add_argument(
        "--out",
        type=Path,
        default=None,
        help="results folder (default results/NAME, or CHECKPOINT/lesions with --checkpoint)",
    )
    lesions.add_argument("--work", type=Path, default=None, help="the study's checkpoints (default runs/study/NAME)")
    lesions.add_argument("--conditions", default=None, metavar="A,B", help="only these conditions (default all)")
    lesions.add_argument("--seeds", type=int, default=None, help="training seeds 0..K-1 (default: the study's)")
    lesions.add_argument("--trials", type=int, default=50, help="paired trials per task (seeds 0..N-1; default 50)")
    lesions.add_argument("--batches", type=int, default=16, help="loss batches of training data (default 16)")
    lesions.add_argument("--batch-size", type=int, default=32, help="samples per loss batch (default 32)")
    lesions.add_argument("--seed", type=int, default=0, help="draws the loss batches, noise, times, permutations")
    lesions.add_argument(
        "--max-steps", type=int, default=None, help="with --checkpoint: env steps per trial (default the task's)"
    )
    lesions.add_argument(
        "--data-root", type=Path, default=None, help="the training datasets' folders, by name, under here"
    )
    lesions.add_argument("--device", default="cpu", help="torch device (default cpu)")


def list_table() -> str:
    from morphformer.study.definitions import STUDIES
    from morphformer.study.runner import estimate

    rows = [("study", "conditions", "seeds", "runs", "budget", "est. hours", "reruns")]
    for study in STUDIES.values():
        hours = sum(estimate(study, study.seeds, study.budget.trials).values()) / 3600
        budget = "calibrated" if study.budget.calibrated else "uncalibrated"
        rows.append(
            (
                study.name,
                str(len(study.conditions)),
                str(study.seeds),
                str(len(study.conditions) * study.seeds),
                budget,
                f"{hours:.1f}",
                study.title,
            )
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]) - 1)]
    lines = [
        "  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=False)) + "  " + row[-1] for row in rows
    ]
    return (
        "\n".join(lines)
        + "\n\nHours: the whole study on this project's 2-core machine, from measured unit costs (an estimate)."
    )


def _check_counts(args: argparse.Namespace) -> None:
    from morphformer.errors import StudyError

    least = {"seeds": 1, "trials": 1, "workers": 1, "ray_train_cpus": 1, "ray_train_gpus": 0}
    for flag, bound in least.items():
        value = getattr(args, flag, None)  # not every action has every flag (`lesions` has no Ray ones)
        if value is not None and value < bound:
            raise StudyError(f"--{flag.replace('_', '-')} must be >= {bound}, got {value}")


def run(args: argparse.Namespace) -> int:
    from morphformer.study.definitions import get_study

    if args.action == "list":
        print(list_table())
        return 0
    if args.action == "lesions":
        _check_lesion_mode(args)
    if args.action == "lesions" and args.checkpoint is not None:
        return run_lesions(args, None, None)
    study = get_study(args.name)
    out = args.out or Path("results") / study.name
    if args.action == "report":
        from morphformer.study.report import write_report

        path = write_report(study, out)
        print(path.read_text())
        print(f"wrote {path} and {path.with_name('table.tex')}")
        return 0
    if args.action == "calibrate":
        from morphformer.study import calibration

        result = calibration.calibrate(study, out)
        print(calibration.describe(result, study))
        print(f"wrote {calibration.write(result, out)}")
        return 0
    _check_counts(args)
    if args.action == "lesions":
        return run_lesions(args, study, out)
    from morphformer.study.runner import RunOptions, run_study, timestamped

    work = args.work or Path("runs") / "study" / study.name
    if args.ray is not None:  # Ray's workers start in folders of their own
        out, work = out.resolve(), work.resolve()
    options = RunOptions(
        out=out,
        work=work,
        seeds=args.seeds or study.seeds,
        trials=args.trials or study.budget.trials,
        workers=args.workers,
        allow_uncalibrated=args.allow_uncalibrated,
        conditions=tuple(c.strip() for c in (args.conditions or "").split(",") if c.strip()),
    )
    log = timestamped(work / "study.log")
    if args.ray is None:
        run_study(study, options, log=log)
        return 0
    from morphformer.cluster import ray_session
    from morphformer.study.runner import check_budget, plan

    check_budget(study, options)  # refusals before Ray starts
    plan(study, options)
    with ray_session(args.ray or None, log):
        from morphformer.study.ray_backend import RayExecutor

        executor = RayExecutor.for_cluster(args.ray_train_cpus, args.ray_train_gpus)
        log(
            f"on Ray: trainings of {executor.train_cpus} CPU(s) and {executor.train_gpus:g} GPU(s) each, "
            f"{executor.jobs} run(s) at a time; blocks of trials on one CPU each"
        )
        run_study(study, options, log=log, executor=executor)
    return 0


def _check_lesion_mode(args: argparse.Namespace) -> None:
    from morphformer.errors import StudyError

    if (args.name is None) == (args.checkpoint is None):
        raise StudyError("study lesions takes a study NAME or --checkpoint DIR (one of the two)")
    study_only = [flag for flag in ("conditions", "seeds", "work") if getattr(args, flag) is not None]
    checkpoint_only = [flag for flag in ("task", "max_steps") if getattr(args, flag) is not None]
    if args.checkpoint is not None and study_only:
        raise StudyError(f"--{', --'.join(study_only)}: a study's options; --checkpoint lesions one checkpoint")
    if args.name is not None and checkpoint_only:
        names = ", --".join(flag.replace("_", "-") for flag in checkpoint_only)
        raise StudyError(f"--{names}: --checkpoint's options; a study's tasks and evaluation are its own")


def run_lesions(args: argparse.Namespace, study, out: Path | None) -> int:
    """`study lesions`: a study's morphology conditions, or one --checkpoint."""
    from morphformer.study import lesions
    from morphformer.study.definitions import Evaluation

    options = lesions.LesionOptions(
        trials=args.trials,
        batches=args.batches,
        batch_size=args.batch_size,
        seed=args.seed,
        evaluation=Evaluation(max_steps=args.max_steps),
        data_root=args.data_root,
        device=args.device,
    )
    if study is not None:
        work = args.work or Path("runs") / "study" / study.name
        conditions = tuple(c.strip() for c in (args.conditions or "").split(",") if c.strip())
        paths = lesions.run_study_lesions(study, out, work, args.seeds or study.seeds, conditions, options)
        for path in paths:
            print(path.with_name(lesions.MARKDOWN_FILE).read_text())
        print(f"wrote {len(paths)} lesion table(s); `morphformer study report {study.name}` shows them")
        return 0
    from morphformer.evaluate.commands import check_checkpoint, task_conditions

    checkpoint = check_checkpoint(args.checkpoint)
    if args.task:  # a task id several robots share: the checkpoint's robot's
        from morphformer.train.checkpoint import saved_config

        tasks = task_conditions(args.task, None, [d.embodiment for d in saved_config(checkpoint).datasets])
    else:
        tasks = lesions.checkpoint_tasks(checkpoint)
    path = lesions.write(args.out or checkpoint / "lesions", lesions.measure(checkpoint, tasks, options))
    print(path.with_name(lesions.MARKDOWN_FILE).read_text())
    print(f"wrote {path} and {path.with_name(lesions.MARKDOWN_FILE)}")
    return 0
