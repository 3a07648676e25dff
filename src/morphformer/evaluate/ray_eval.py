"""`morphformer eval --ray [ADDRESS]`: the trials of `eval --workers W` on W Ray actors instead of W
local processes.

The seeds are split into the same pieces as locally (`rollout.shards`), each piece seeds its own
sampling, and the results are sorted by seed: summary.json and the per-trial files equal those of a
local run with the same --workers. Each actor holds one CPU, loads the checkpoint once per embodiment
and runs the pieces it is given; a lost actor is restarted and its piece run again.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from morphformer.cluster import require_ray
from morphformer.evaluate.periodic import CheckpointLoader
from morphformer.evaluate.rollout import Condition, RolloutConfig, TaskResult, TrialResult, shards, task_results

ray = require_ray()
MAX_RETRIES = 3  # restarts of a lost actor, and runs of the piece it held


class TrialWorker:
    """A Ray actor: one checkpoint, a policy per embodiment, one torch thread (as a local worker)."""

    def __init__(self, checkpoint_dir: str):
        import torch

        torch.set_num_threads(1)
        self.loader = CheckpointLoader(Path(checkpoint_dir))
        self.policies = {}

    def run(self, condition: Condition, seeds: list[int], config: RolloutConfig) -> list[TrialResult]:
        from morphformer.evaluate.rollout import trials_in_process

        if condition[0] not in self.policies:
            self.policies[condition[0]] = self.loader(condition[0])
        return trials_in_process(self.policies[condition[0]], condition, seeds, config)


def evaluate_on_ray(
    checkpoint_dir: Path, conditions: Sequence[Condition], config: RolloutConfig
) -> dict[Condition, TaskResult]:
    """`evaluate_checkpoint` on the Ray this process is connected to (cluster.ray_session)."""
    from ray.util import ActorPool

    pieces = shards(conditions, config)
    actor = ray.remote(num_cpus=1, max_restarts=MAX_RETRIES, max_task_retries=MAX_RETRIES)(TrialWorker)
    actors = [actor.remote(str(Path(checkpoint_dir).resolve())) for _ in range(min(config.workers, len(pieces)))]
    pool = ActorPool(actors)
    trials = {c: [] for c in conditions}
    for (condition, _), results in zip(
        pieces, pool.map(lambda worker, piece: worker.run.remote(*piece, config), pieces), strict=True
    ):
        trials[condition].extend(results)
    for worker in actors:
        ray.kill(worker)
    return task_results(trials, config.replan_steps)
