"""Where does a trained image-track policy think the objects are? Its localisation head on held-out layouts.

An rgb policy co-trained with `model.localization_dim` has a head that predicts the environment
state from its image tokens (docs/design/model.md). This script renders the first frame of the
held-out layouts the evaluation uses (seeds 0..layouts-1), runs the checkpoint's vision tower,
projector and head exactly as a training batch would, and prints the median xy error in cm of the
object and the target per task: the same figures `morphformer pretrain-vision` reports for a tower
alone, so the two can be set side by side. A grasp needs about 1 cm. `--seed 1000000` reads the
layouts the demonstrations were collected on instead (`sim.collect.DEMO_SEED`, the first of them):
set beside the held-out figures, the head's gap between the layouts it trained on and new ones.

    OMP_NUM_THREADS=1 MUJOCO_GL=egl python bench/policy_localization.py \
        --checkpoint runs/train/sim_panda_so101_rgb/checkpoints/step_00006000 [--tasks panda:cube_in_bowl,...] \
        [--layouts 50] [--seed 0] [--json]

Without --tasks it takes the tasks the checkpoint's datasets were recorded from.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import argparse
import json

import numpy as np
import torch


def head_errors_cm(policy, embodiment: str, task: str, layouts: int, first_seed: int = 0) -> dict[str, float]:
    """-> median xy error (cm) of the head's object and target on the first frames of the layouts of
    seeds first_seed..first_seed+layouts-1."""
    from morphformer.data.transforms import collate
    from morphformer.embodiment import EmbodimentBatch
    from morphformer.sim import make_env
    from morphformer.train.pretrain_vision import median_xy_errors_cm, xy_targets

    emb = policy.embodiments[embodiment]
    env = make_env(embodiment, task, obs_mode="rgb", image_size=policy.model.config.vision.image_size)
    try:
        observations = [env.reset(seed=seed)[0] for seed in range(first_seed, first_seed + layouts)]
    finally:
        env.close()
    batch = collate(
        [policy.transform(dict(obs), emb.name) for obs in observations], EmbodimentBatch.from_embodiments([emb])
    )
    with torch.no_grad():
        predicted, _ = policy.model.localize(batch.obs, *policy.model.embed_prefix(batch.obs))
    stats = policy.transform.norm_stats[emb.name].env_state
    predicted_xy = xy_targets(stats.unnormalize(predicted.numpy()[:, : stats.dim]))
    return median_xy_errors_cm(predicted_xy, xy_targets(np.stack([obs["environment_state"] for obs in observations])))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", required=True, help="step or run folder written by `morphformer train`")
    parser.add_argument("--tasks", default="", help="embodiment:task,... (default: the checkpoint's datasets' tasks)")
    parser.add_argument("--layouts", type=int, default=50, help="layouts per task")
    parser.add_argument(
        "--seed", type=int, default=0, help="first layout's seed: 0 the evaluation's held-out ones, 1000000 the demos'"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = parser.parse_args()

    from morphformer.policy import load_policy
    from morphformer.sim.collect import DEMO_SEED
    from morphformer.train.checkpoint import resolve_checkpoint, saved_config
    from morphformer.train.pretrain_vision import parse_tasks, tasks_of

    torch.set_num_threads(1)
    policy = load_policy(args.checkpoint)
    if policy.model.localization is None:
        raise SystemExit(
            f"{args.checkpoint}: the model has no localisation head (trained without model.localization_dim)"
        )
    if args.layouts < 1 or args.seed < 0:
        raise SystemExit("--layouts must be >= 1 and --seed >= 0")
    tasks = (
        parse_tasks(args.tasks) if args.tasks else tasks_of(saved_config(resolve_checkpoint(args.checkpoint)).datasets)
    )
    # "heldout" for the evaluation's seeds (as earlier reports), "demos" for the collection's.
    which = "demos" if args.seed >= DEMO_SEED else "heldout"
    report = {"checkpoint": args.checkpoint, "layouts": args.layouts, "first_seed": args.seed, which: {}}
    for embodiment, task in tasks:
        report[which][f"{embodiment}/{task}"] = errors = head_errors_cm(
            policy, embodiment, task, args.layouts, args.seed
        )
        print(
            f"{embodiment}/{task}: median xy error object {errors['object_xy_cm']} cm, target {errors['target_xy_cm']} cm"
        )
    if args.json:
        print(json.dumps(report))


if __name__ == "__main__":
    main()
