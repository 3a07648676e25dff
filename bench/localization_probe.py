"""Can a vision tower trained from scratch find the objects? A probe of the image track's perception.

Renders the first frame of `--scenes` layouts of a task (both cameras; seeds from 1,000,000 like
the collected demonstrations) and of `--heldout` evaluation layouts (seeds 0..), then trains
the model's own SigLIP tower at `--image-size` / `--patch-size` (the `small` preset's width and
depth) with the model's `LocalizationHead` to regress the object's and the target's xy, from
scratch (MSE on standardised targets, AdamW 1e-3, batch 32). Prints the median xy error in cm on
the held-out layouts. The policy's localisation co-training (`model.localization_dim`) sees
the same tokens, so a size at which this probe cannot find the object is too small for the policy.

    OMP_NUM_THREADS=1 python bench/localization_probe.py --embodiment panda --task cube_in_bowl \
        [--image-size 64] [--patch-size 8] [--scenes 2000] [--heldout 200] [--steps 1500] [--json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import dataclasses
import json
import time

import numpy as np
import torch
import torch.nn.functional as F

from morphformer.model.configuration import get_config
from morphformer.model.pi05 import LocalizationHead
from morphformer.model.siglip import SiglipVisionTower
from morphformer.sim.env import make_env

COLLECTION_SEED = 1_000_000
BATCH = 32


def render_scenes(embodiment: str, task: str, image_size: int, seeds: range) -> tuple[torch.Tensor, np.ndarray]:
    """-> images [n, cameras, 3, S, S] in [-1, 1], targets [n, 4] (object xy, target xy in m)."""
    env = make_env(embodiment, task, obs_mode="rgb", image_size=image_size)
    images, targets = [], []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        frames = np.stack([obs["images"][camera] for camera in sorted(obs["images"])])
        images.append(torch.from_numpy(frames).permute(0, 3, 1, 2))
        env_state = obs["environment_state"]
        targets.append(np.concatenate([env_state[0:2], env_state[7:9]]))
    env.close()
    return torch.stack(images).float() / 127.5 - 1, np.stack(targets).astype(np.float32)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--embodiment", default="panda")
    parser.add_argument("--task", default="cube_in_bowl")
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--patch-size", type=int, default=8)
    parser.add_argument("--scenes", type=int, default=2000)
    parser.add_argument("--heldout", type=int, default=200)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args(argv)
    if args.image_size % args.patch_size:
        parser.error(f"--image-size {args.image_size} is not a multiple of --patch-size {args.patch_size}")
    torch.manual_seed(args.seed)
    started = time.perf_counter()
    train_x, train_y = render_scenes(
        args.embodiment, args.task, args.image_size, range(COLLECTION_SEED, COLLECTION_SEED + args.scenes)
    )
    test_x, test_y = render_scenes(args.embodiment, args.task, args.image_size, range(args.heldout))
    mean, std = train_y.mean(0), train_y.std(0) + 1e-6
    vision = dataclasses.replace(get_config("small").vision, image_size=args.image_size, patch_size=args.patch_size)
    tower, head = SiglipVisionTower(vision), LocalizationHead(vision.width, 4)
    params = list(tower.parameters()) + list(head.parameters())
    optimizer = torch.optim.AdamW(params, lr=1e-3, weight_decay=1e-4)

    def predict(images: torch.Tensor) -> torch.Tensor:  # [b, cameras, 3, S, S] -> [b, 4] standardised
        tokens = tower(images.flatten(0, 1)).unflatten(0, images.shape[:2]).flatten(1, 2)
        return head(tokens, torch.ones(tokens.shape[:2], dtype=torch.bool))

    targets = torch.from_numpy((train_y - mean) / std)
    for _ in range(args.steps):
        index = torch.randint(0, len(train_x), (BATCH,))
        loss = F.mse_loss(predict(train_x[index]), targets[index])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        predicted = torch.cat([predict(chunk) for chunk in test_x.split(64)]).numpy() * std + mean
    error_cm = np.abs(predicted - test_y) * 100
    result = {
        "embodiment": args.embodiment,
        "task": args.task,
        "image_size": args.image_size,
        "patch_size": args.patch_size,
        "scenes": args.scenes,
        "steps": args.steps,
        "object_xy_cm": round(float(np.median(np.linalg.norm(error_cm[:, 0:2], axis=1))), 2),
        "target_xy_cm": round(float(np.median(np.linalg.norm(error_cm[:, 2:4], axis=1))), 2),
        "final_loss": round(loss.item(), 4),
        "seconds": round(time.perf_counter() - started),
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{args.embodiment}/{args.task} at {args.image_size} px, patch {args.patch_size}: held-out median xy error "
            f"object {result['object_xy_cm']} cm, target {result['target_xy_cm']} cm "
            f"({args.scenes} scenes, {args.steps} steps, {result['seconds']} s)"
        )
    return result


if __name__ == "__main__":
    main()
