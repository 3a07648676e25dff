"""Evaluating checkpoints: a picklable checkpoint loader, and the trainer's periodic-eval hook
that appends one JSON line per evaluated step (the learning curve of SR vs training step).

    hook = eval_hook([("panda", "cube_in_bowl")], RolloutConfig(trials=50), "runs/x/eval_curve.jsonl")
    train(config.replace(eval_interval=500), on_eval=hook)
    learning_curves({"ours": read_curve("runs/x/eval_curve.jsonl")}, "curve.png")
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from morphformer.evaluate.rollout import (
    Condition,
    EnvSource,
    RolloutConfig,
    TaskResult,
    evaluate_policy,
    sim_env_factory,
)
from morphformer.evaluate.stats import SuccessRate

if TYPE_CHECKING:
    from morphformer.policy import RobotPolicy


@dataclass(frozen=True)
class CheckpointLoader:
    """`embodiment -> policy` from a checkpoint folder; picklable, so each worker loads its own."""

    checkpoint_dir: Path

    def __call__(self, embodiment: str) -> RobotPolicy:
        from morphformer.policy import load_policy

        return load_policy(self.checkpoint_dir, embodiment=embodiment)


def evaluate_checkpoint(
    checkpoint_dir: str | Path,
    conditions: Sequence[Condition],
    config: RolloutConfig,
    envs: EnvSource = sim_env_factory,
) -> dict[Condition, TaskResult]:
    return evaluate_policy(CheckpointLoader(Path(checkpoint_dir)), conditions, config, envs)


def eval_hook(
    conditions: Sequence[Condition], config: RolloutConfig, curve_path: str | Path
) -> Callable[[int, Path], None]:
    """`on_eval(step, checkpoint_dir)` for `morphformer.train.trainer.train`: evaluates the
    checkpoint and appends `{"step", "results": [per-task stats]}` to `curve_path`."""
    curve_path = Path(curve_path)

    def on_eval(step: int, checkpoint_dir: Path) -> None:
        results = evaluate_checkpoint(checkpoint_dir, conditions, config)
        curve_path.parent.mkdir(parents=True, exist_ok=True)
        with curve_path.open("a") as f:
            f.write(json.dumps({"step": step, "results": [r.summary() for r in results.values()]}) + "\n")

    return on_eval


def read_curve(curve_path: str | Path) -> list[tuple[int, dict[Condition, SuccessRate]]]:
    """The JSON lines of `eval_hook` as (step, {(embodiment, task): SuccessRate}), by step."""
    points = []
    for line in Path(curve_path).read_text().splitlines():
        entry = json.loads(line)
        rates = {
            (r["embodiment"], r["task"]): SuccessRate(
                r["successes"], r["trials"], r["ci_low"], r["ci_high"], r["mean_time_to_success"]
            )
            for r in entry["results"]
        }
        points.append((int(entry["step"]), rates))
    return sorted(points, key=lambda point: point[0])
