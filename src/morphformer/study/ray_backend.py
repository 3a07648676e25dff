"""A study's trainings and blocks of trials as Ray tasks (`morphformer study run NAME --ray [ADDRESS]`).

- One (condition, seed) training is one task declaring `train_cpus` CPUs (its torch threads) and
  `train_gpus` GPUs. When its worker is lost (killed, out of memory, its node gone) Ray runs it again,
  up to MAX_RETRIES times; the trainer resumes from the run folder's last complete checkpoint, so the
  retry continues there and ends on the same weights.
- One block of trials is one task on one CPU (`runner.run_block`, one torch thread, as locally); a
  worker process keeps the policy it loaded for the next block of the same checkpoint.
- This process, the driver, keeps every file the local runner writes (trials.csv after each block,
  summary.json at the end), so a study on Ray resumes, and ends, exactly as a local one. Several jobs
  are in flight at once (as many trainings as the cluster holds); their threads here only wait on Ray.
- Every task reads and writes `--work` and `--out`: on a cluster, a path that every node shares.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

from morphformer.cluster import require_ray
from morphformer.errors import MorphformerError
from morphformer.evaluate.rollout import TrialResult
from morphformer.study.runner import Block, Job, block_args, run_block, train_job

ray = require_ray()
MAX_RETRIES = 3  # runs again of a task whose worker was lost
POLL = 1.0  # s between looks at a stop request while waiting on Ray


class Stopped(Exception):
    """Another job failed (or the run was interrupted): this one gives up its tasks."""


def _train(job: Job, threads: int, train: Callable[[Job], None]) -> None:
    """A training task: the trainer on `threads` torch threads (its declared CPUs)."""
    import torch

    torch.set_num_threads(threads)
    train(job)


_train_task = ray.remote(_train)
_block_task = ray.remote(run_block)


def _value(ref):
    """ray.get, with a user error raised in a task raised as itself (one line, as a local run gives)."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as err:
        if isinstance(err.cause, MorphformerError):
            raise err.cause from None
        raise


class RayExecutor:
    """`runner.Executor` on the Ray this process is connected to (cluster.ray_session).

    `train` is what a training task runs (`runner.train_job`; tests wrap it to kill a worker)."""

    def __init__(
        self, train_cpus: int = 1, train_gpus: float = 0.0, jobs: int = 1, train: Callable[[Job], None] = train_job
    ):
        self.train_cpus, self.train_gpus, self.jobs, self.train_function = train_cpus, train_gpus, jobs, train
        self.stop = threading.Event()

    @classmethod
    def for_cluster(cls, train_cpus: int = 1, train_gpus: float | None = None, **kwargs) -> RayExecutor:
        """Sized by the cluster's resources now: one GPU per training where it has GPUs (unless
        `train_gpus` says otherwise), and as many jobs in flight as trainings fit at once."""
        resources = ray.cluster_resources()
        gpus = resources.get("GPU", 0.0)
        train_gpus = (1.0 if gpus else 0.0) if train_gpus is None else train_gpus
        fit = [resources.get("CPU", 1.0) / train_cpus, *([gpus / train_gpus] if train_gpus else [])]
        return cls(train_cpus, train_gpus, max(1, math.floor(min(fit))), **kwargs)

    def run_jobs(self, run: Callable[[int], None], indices: Sequence[int]) -> None:
        """`self.jobs` jobs at a time, in order; the first failure stops the others and is raised."""
        self.stop.clear()
        pool = ThreadPoolExecutor(self.jobs, thread_name_prefix="study-job")
        futures = [pool.submit(run, i) for i in indices]
        try:
            done, _ = wait(futures, return_when=FIRST_EXCEPTION)
            for future in futures:
                if future in done and future.exception() is not None:
                    raise future.exception()
        finally:
            self.stop.set()
            pool.shutdown(wait=True, cancel_futures=True)

    def _results(self, refs: Sequence) -> Iterator:
        """(ref, result) as each finishes, in any order; Stopped (its tasks cancelled) when asked to stop."""
        pending = list(refs)
        while pending:
            if self.stop.is_set():
                for ref in pending:
                    ray.cancel(ref, force=True)
                raise Stopped
            ready, pending = ray.wait(pending, num_returns=1, timeout=POLL)
            yield from ((ref, _value(ref)) for ref in ready)

    def train(self, job: Job) -> None:
        task = _train_task.options(
            num_cpus=self.train_cpus, num_gpus=self.train_gpus, max_retries=MAX_RETRIES, name=f"train {job.label}"
        )
        for _ in self._results([task.remote(job, self.train_cpus, self.train_function)]):
            pass

    def evaluate(self, job: Job, blocks: list[Block], on_block: Callable[[Block, list[TrialResult]], None]) -> None:
        task = _block_task.options(num_cpus=1, max_retries=MAX_RETRIES, name=f"trials {job.label}")
        refs = {task.remote(*block_args(job, block)): block for block in blocks}
        for ref, trials in self._results(list(refs)):
            on_block(refs[ref], trials)
