"""One block of a study's trials on embedded Ray against local worker processes, on this machine.

A tiny state-track checkpoint (sim_panda/baseline on cube_in_bowl: 2 demonstrations, 4 steps at batch
4) is trained first; then one block of the study's default evaluation (`Evaluation()`: 20 seeds on 10
envs, the task's time limit) is run `--repeats` times each way, interleaved: by `LocalExecutor(workers)`
(what `study run --workers W` does for a job: a fresh process pool) and by `RayExecutor` (what
`study run --ray` does: one Ray task on a worker process that stays, with the policy it loaded). Each
timing is the block's wall time from submission to its results in the driver; Ray's start is timed on
its own. The two ways' trials must be equal.

    python bench/ray_block_timing.py [--workers 2] [--repeats 3] [--out results/ray_timing/NAME.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import tempfile
import time
from pathlib import Path


def _job(work: Path):
    from morphformer.study import runner
    from morphformer.study.definitions import Budget, Condition, Study

    study = Study(
        name="ray_timing",
        title="one tiny condition",
        conditions=(Condition("baseline", "sim_panda/baseline", "pi0.5", train_tasks=("cube_in_bowl",)),),
        budget=Budget(demos=2, train_steps=4, trials=20, calibrated=True),
        overrides=("batch_size=4",),
    )
    (job,) = runner.plan(study, runner.RunOptions(out=work / "results", work=work, seeds=1, trials=20))
    runner.collect_datasets(runner.data_needs([job]), work, 1, print)
    runner.train_job(job)
    return job


def _timed(executor, job, block) -> tuple[float, list]:
    got = []
    start = time.perf_counter()
    executor.evaluate(job, [block], lambda _, trials: got.extend(trials))
    return time.perf_counter() - start, got


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()

    import ray

    from morphformer.cluster import start_embedded
    from morphformer.study import runner
    from morphformer.study.ray_backend import RayExecutor

    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        job = _job(Path(tmp))
        (block,) = runner.blocks_to_run(job, {})
        start = time.perf_counter()
        start_embedded(num_cpus=args.workers)
        ray_start = time.perf_counter() - start
        local, on_ray = runner.LocalExecutor(args.workers), RayExecutor()
        times = {"local": [], "ray": []}
        for _ in range(args.repeats):
            (seconds_local, trials_local), (seconds_ray, trials_ray) = (
                _timed(local, job, block),
                _timed(on_ray, job, block),
            )
            if trials_local != trials_ray:
                raise SystemExit("the two ways' trials differ")
            times["local"].append(round(seconds_local, 1))
            times["ray"].append(round(seconds_ray, 1))
            print(f"local {seconds_local:.1f} s, ray {seconds_ray:.1f} s", flush=True)
            _report(args, block, ray_start, times, load_start)  # after every repeat: a busy machine may stop it
        ray.shutdown()


def _report(args, block, ray_start: float, times: dict, load_start: tuple) -> None:
    from morphformer.study import results

    report = {
        "block": {"task": "panda/cube_in_bowl", "trials": len(block[2]), "evaluation": "Evaluation() defaults"},
        "checkpoint": "sim_panda/baseline, 2 demonstrations, 4 steps at batch 4 (tiny model)",
        "local_workers": args.workers,
        "ray_num_cpus": args.workers,
        "ray_start_seconds": round(ray_start, 1),
        "seconds": times,
        "ratio_ray_over_local": [round(r / w, 2) for r, w in zip(times["ray"], times["local"], strict=True)],
        "load_average_1min": {"start": round(load_start[0], 1), "end": round(os.getloadavg()[0], 1)},
        "machine": results.machine(),
        "trials_equal": True,
    }
    print(json.dumps(report, indent=1))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
