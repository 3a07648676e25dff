"""Can a vision tower trained from scratch find the objects? A probe of the image track's perception.

Renders the first frame of `--scenes` layouts of each task (both cameras; seeds from 1,000,000 like
the collected demonstrations) and of `--heldout` evaluation layouts (seeds 0..), then trains
the model's own SigLIP tower at `--image-size` / `--patch-size` (the `small` preset's width and
depth) with the model's `LocalizationHead` to regress the object's and the target's xy, from
scratch (MSE on standardised targets, AdamW 1e-3, batch 32). Prints the median xy error in cm on
the held-out layouts. The policy's localisation co-training (`model.localization_dim`) sees
the same tokens, so a size at which this probe cannot find the object is too small for the policy.
`--frames ROOT,...` adds every `--frame-stride`-th frame of recorded image datasets (`morphformer
collect --obs rgb`, with their environment state), where the arm is in view and the object moves
with it; their last 10 % of episodes are held out and reported too. `--save FILE` writes the
trained tower (`vision.*`), which `--init_vision=FILE` starts a policy from.

    OMP_NUM_THREADS=1 python bench/localization_probe.py [--tasks panda:cube_in_bowl,so101:orange_on_plate] \
        [--image-size 64] [--patch-size 8] [--scenes 2000] [--heldout 200] [--steps 1500] \
        [--frames data/panda_cube_in_bowl_rgb] [--frame-stride 4] [--save F] [--json]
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

from morphformer.data.transforms import resize_with_pad
from morphformer.model.configuration import get_config
from morphformer.model.pi05 import LocalizationHead
from morphformer.model.siglip import SiglipVisionTower
from morphformer.sim.env import make_env

COLLECTION_SEED = 1_000_000
BATCH = 32
HELDOUT_EPISODES = 0.1  # of a --frames dataset, its last episodes


def xy_targets(env_state: np.ndarray) -> np.ndarray:
    """environment state [..., 14] (object pose, target pose) -> [..., 4] object xy, target xy."""
    return np.concatenate([env_state[..., 0:2], env_state[..., 7:9]], axis=-1)


def render_scenes(embodiment: str, task: str, image_size: int, seeds: range) -> tuple[torch.Tensor, np.ndarray]:
    """-> images [n, cameras, 3, S, S] in [-1, 1] (the policy's own conversion), targets [n, 4] (object xy, target xy in m)."""
    env = make_env(embodiment, task, obs_mode="rgb", image_size=image_size)
    images, targets = [], []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        images.append(
            torch.stack([resize_with_pad(obs["images"][camera], image_size) for camera in sorted(obs["images"])])
        )
        targets.append(xy_targets(obs["environment_state"]))
    env.close()
    return torch.stack(images), np.stack(targets).astype(np.float32)


def recorded_frames(root: str, image_size: int, stride: int) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
    """Every `stride`-th frame of a LeRobot image dataset -> images [n, cameras, 3, S, S], targets
    [n, 4], held_out [n] bool (the frame's episode is among the last HELDOUT_EPISODES)."""
    from pathlib import Path

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(Path(root).name, root=root)
    cameras = sorted(key for key in dataset.meta.camera_keys)
    first_heldout = round(dataset.meta.total_episodes * (1 - HELDOUT_EPISODES))
    images, targets, held_out = [], [], []
    for index in range(0, len(dataset), stride):
        frame = dataset[index]
        images.append(torch.stack([resize_with_pad(frame[camera], image_size) for camera in cameras]))
        targets.append(xy_targets(frame["observation.environment_state"].numpy()))
        held_out.append(int(frame["episode_index"]) >= first_heldout)
    return torch.stack(images), np.stack(targets).astype(np.float32), np.array(held_out)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", default="panda:cube_in_bowl", help="embodiment:task, comma-separated")
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--patch-size", type=int, default=8)
    parser.add_argument("--scenes", type=int, default=2000)
    parser.add_argument("--heldout", type=int, default=200)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--frames", default="", help="recorded image datasets (roots, comma-separated) to train on too")
    parser.add_argument("--frame-stride", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--save", default="", help="write the trained tower's vision.* tensors here (safetensors)")
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args(argv)
    if args.image_size % args.patch_size:
        parser.error(f"--image-size {args.image_size} is not a multiple of --patch-size {args.patch_size}")
    torch.manual_seed(args.seed)
    started = time.perf_counter()
    tasks = [tuple(pair.split(":")) for pair in args.tasks.split(",")]
    train_x, train_y, test_x, test_y, test_task = [], [], [], [], []
    for i, (embodiment, task) in enumerate(tasks):
        x, y = render_scenes(embodiment, task, args.image_size, range(COLLECTION_SEED, COLLECTION_SEED + args.scenes))
        train_x.append(x)
        train_y.append(y)
        x, y = render_scenes(embodiment, task, args.image_size, range(args.heldout))
        test_x.append(x)
        test_y.append(y)
        test_task += [i] * len(y)
    frame_sets = {}  # dataset root -> its held-out frames
    for root in filter(None, args.frames.split(",")):
        x, y, held_out = recorded_frames(root, args.image_size, args.frame_stride)
        train_x.append(x[~held_out])
        train_y.append(y[~held_out])
        frame_sets[root] = (x[held_out], y[held_out])
    train_x, test_x = torch.cat(train_x), torch.cat(test_x)
    train_y, test_y, test_task = np.concatenate(train_y), np.concatenate(test_y), np.array(test_task)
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

    def median_errors_cm(images: torch.Tensor, truth: np.ndarray) -> dict[str, float]:
        with torch.no_grad():
            predicted = torch.cat([predict(chunk) for chunk in images.split(64)]).numpy() * std + mean
        error = np.linalg.norm((predicted - truth).reshape(len(truth), 2, 2), axis=-1) * 100
        return {
            "object_xy_cm": round(float(np.median(error[:, 0])), 2),
            "target_xy_cm": round(float(np.median(error[:, 1])), 2),
        }

    if args.save:
        from safetensors.torch import save_file

        save_file({f"vision.{k}": v.contiguous() for k, v in tower.state_dict().items()}, args.save)
    per_task = {
        f"{e}/{t}": median_errors_cm(test_x[torch.from_numpy(test_task == i)], test_y[test_task == i])
        for i, (e, t) in enumerate(tasks)
    }
    per_dataset = {root: median_errors_cm(x, y) for root, (x, y) in frame_sets.items()}
    result = {
        "tasks": per_task,
        "recorded_frames": per_dataset,
        "frame_stride": args.frame_stride,
        "image_size": args.image_size,
        "patch_size": args.patch_size,
        "scenes": args.scenes,
        "steps": args.steps,
        "final_loss": round(loss.item(), 4),
        "seconds": round(time.perf_counter() - started),
    }
    if args.json:
        print(json.dumps(result))
    else:
        for name, errors in per_task.items():
            print(
                f"{name} at {args.image_size} px, patch {args.patch_size}: held-out median xy error "
                f"object {errors['object_xy_cm']} cm, target {errors['target_xy_cm']} cm"
            )
        for root, errors in per_dataset.items():
            print(
                f"{root}, held-out episodes' frames: median xy error "
                f"object {errors['object_xy_cm']} cm, target {errors['target_xy_cm']} cm"
            )
        print(f"({args.scenes} scenes per task, {args.steps} steps, {result['seconds']} s)")
    return result


if __name__ == "__main__":
    main()
