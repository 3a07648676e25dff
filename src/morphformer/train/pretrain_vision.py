"""`morphformer pretrain-vision`: a vision tower that finds the objects, for the image track.

PaliGemma's SigLIP comes pretrained (localisation among its tasks); the CPU benchmark trains its
small tower from scratch, and 200 demonstrations per task are too few layouts to learn where the
objects are from (docs/results.md, "The image track"). Rendering a layout costs
milliseconds, so this command renders the first frame of `scenes` layouts of each sim task (both
cameras; seeds from 1,000,000 like the collected demonstrations), optionally adds every
`frame_stride`-th frame of recorded image datasets (the arm in view, the object in the gripper),
and trains a fresh SigLIP tower with the model's `LocalizationHead` to regress the object's and
the target's xy (MSE on standardised targets, AdamW 1e-3, batch 32). It reports the median xy
error in cm on held-out layouts (seeds 0.., as evaluation) and on the recorded datasets' last
10 % of episodes, and writes the tower's `vision.*` tensors, which
`morphformer train --init_vision=FILE` starts a policy from (the `sim_*_rgb` presets train it on at `vision_lr`).

    morphformer pretrain-vision --config sim_panda_so101_rgb --out runs/vision/tower.safetensors \\
        [--tasks panda:cube_in_bowl,so101:orange_on_plate] [--scenes 1000] [--steps 2000] [--frames ROOT,...] \\
        [--model.vision.image_size=96 ...]   # config overrides, as `morphformer train` takes them
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from morphformer.data.transforms import resize_with_pad
from morphformer.errors import ConfigError
from morphformer.files import replacing
from morphformer.model.configuration import SiglipConfig
from morphformer.model.pi05 import LocalizationHead
from morphformer.model.siglip import SiglipVisionTower

TRAIN_SEED = 1_000_000  # the collected demonstrations' first layout (`morphformer collect --seed`)
BATCH = 32
HELDOUT_EPISODES = 0.1  # of a recorded dataset, its last episodes


@dataclass(frozen=True)
class PretrainPlan:
    tasks: tuple[tuple[str, str], ...]  # (embodiment, task) pairs of the sim
    scenes: int = 1000  # rendered training layouts per task
    heldout: int = 100  # held-out layouts per task (seeds 0..)
    steps: int = 2000
    frames: tuple[str, ...] = ()  # recorded image datasets (roots) to train on too
    frame_stride: int = 4
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.tasks:
            raise ConfigError("pretrain-vision needs at least one embodiment:task (--tasks, or a config's datasets)")
        for flag, value, low in (
            ("--scenes", self.scenes, 1),
            ("--heldout", self.heldout, 1),
            ("--steps", self.steps, 1),
            ("--frame-stride", self.frame_stride, 1),
        ):
            if value < low:
                raise ConfigError(f"{flag} must be >= {low}, got {value}")


def xy_targets(env_state: np.ndarray) -> np.ndarray:
    """environment state [..., 14] (object pose, target pose) -> [..., 4] object xy, target xy."""
    return np.concatenate([env_state[..., 0:2], env_state[..., 7:9]], axis=-1)


def median_xy_errors_cm(predicted: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """xy [n, 4] (object, target; m) predicted and true -> their median distances in cm."""
    error = np.linalg.norm((predicted - truth).reshape(len(truth), 2, 2), axis=-1) * 100
    return {
        "object_xy_cm": round(float(np.median(error[:, 0])), 2),
        "target_xy_cm": round(float(np.median(error[:, 1])), 2),
    }


def render_layouts(embodiment: str, task: str, image_size: int, seeds: range) -> tuple[torch.Tensor, np.ndarray]:
    """-> images [n, cameras, 3, S, S] in [-1, 1] (the policy's own conversion), targets [n, 4] (m)."""
    from morphformer.sim import make_env

    env = make_env(embodiment, task, obs_mode="rgb", image_size=image_size)
    images, targets = [], []
    try:
        for seed in seeds:
            obs, _ = env.reset(seed=seed)
            images.append(torch.stack([resize_with_pad(obs["images"][c], image_size) for c in sorted(obs["images"])]))
            targets.append(xy_targets(obs["environment_state"]))
    finally:
        env.close()
    return torch.stack(images), np.stack(targets).astype(np.float32)


def recorded_frames(root: str, image_size: int, stride: int) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
    """Every `stride`-th frame of a LeRobot image dataset with an environment state -> images
    [n, cameras, 3, S, S], targets [n, 4], held_out [n] bool (the frame's episode is among the last
    HELDOUT_EPISODES)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    key = "observation.environment_state"
    dataset = LeRobotDataset(Path(root).name, root=root)
    if key not in dataset.meta.features or not dataset.meta.camera_keys:
        raise ConfigError(
            f"--frames {root}: needs cameras and {key}; record it with `morphformer collect --obs-mode rgb`"
        )
    cameras = sorted(dataset.meta.camera_keys)
    first_heldout = round(dataset.meta.total_episodes * (1 - HELDOUT_EPISODES))
    images, targets, held_out = [], [], []
    for index in range(0, len(dataset), stride):
        frame = dataset[index]
        images.append(torch.stack([resize_with_pad(frame[camera], image_size) for camera in cameras]))
        targets.append(xy_targets(frame[key].numpy()))
        held_out.append(int(frame["episode_index"]) >= first_heldout)
    return torch.stack(images), np.stack(targets).astype(np.float32), np.array(held_out)


def pretrain_vision(vision: SiglipConfig, plan: PretrainPlan, progress: bool = True) -> tuple[SiglipVisionTower, dict]:
    """-> a tower of `vision`'s size trained to find the objects, and its report (median xy errors
    in cm by task and by recorded dataset, the final loss, seconds)."""
    torch.manual_seed(plan.seed)
    started = time.perf_counter()
    size = vision.image_size
    train_x, train_y, test_sets = [], [], {}
    for embodiment, task in tqdm(plan.tasks, desc="render layouts", disable=not progress):
        x, y = render_layouts(embodiment, task, size, range(TRAIN_SEED, TRAIN_SEED + plan.scenes))
        train_x.append(x)
        train_y.append(y)
        test_sets[f"{embodiment}/{task}"] = render_layouts(embodiment, task, size, range(plan.heldout))
    for root in tqdm(plan.frames, desc="read recorded frames", disable=not progress):
        x, y, held_out = recorded_frames(root, size, plan.frame_stride)
        train_x.append(x[torch.from_numpy(~held_out)])
        train_y.append(y[~held_out])
        test_sets[root] = (x[torch.from_numpy(held_out)], y[held_out])
    images, truth = torch.cat(train_x), np.concatenate(train_y)
    mean, std = truth.mean(0), truth.std(0) + 1e-6
    targets = torch.from_numpy((truth - mean) / std)
    tower, head = SiglipVisionTower(vision), LocalizationHead(vision.width, 4)
    optimizer = torch.optim.AdamW([*tower.parameters(), *head.parameters()], lr=1e-3, weight_decay=1e-4)

    def predict(batch: torch.Tensor) -> torch.Tensor:  # [b, cameras, 3, S, S] -> [b, 4] standardised
        tokens = tower(batch.flatten(0, 1)).unflatten(0, batch.shape[:2]).flatten(1, 2)
        return head(tokens, torch.ones(tokens.shape[:2], dtype=torch.bool))

    bar = tqdm(range(plan.steps), desc="pretrain vision", disable=not progress)
    for _ in bar:
        index = torch.randint(0, len(images), (BATCH,))
        loss = F.mse_loss(predict(images[index]), targets[index])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        bar.set_postfix(loss=f"{loss.item():.4f}", refresh=False)

    def median_errors_cm(x: torch.Tensor, y: np.ndarray) -> dict[str, float]:
        with torch.no_grad():
            predicted = torch.cat([predict(chunk) for chunk in x.split(64)]).numpy() * std + mean
        return median_xy_errors_cm(predicted, y)

    tower.eval()
    report = {
        "heldout": {name: median_errors_cm(x, y) for name, (x, y) in test_sets.items() if len(y)},
        "image_size": size,
        "patch_size": vision.patch_size,
        "scenes": plan.scenes,
        "frames": list(plan.frames),
        "frame_stride": plan.frame_stride,
        "steps": plan.steps,
        "final_loss": round(loss.item(), 4),
        "seconds": round(time.perf_counter() - started),
    }
    return tower, report


def save_tower(tower: SiglipVisionTower, path: Path) -> None:
    """The tower's `vision.*` tensors into `path` (safetensors) through a temporary file and one rename."""
    from safetensors.torch import save_file

    with replacing(path) as tmp:
        save_file({f"vision.{k}": v.contiguous() for k, v in tower.state_dict().items()}, str(tmp))


def parse_tasks(text: str) -> tuple[tuple[str, str], ...]:
    """ "panda:cube_in_bowl,so101:orange_on_plate" -> the pairs, each a built-in sim task."""
    from morphformer.sim.tasks import TASKS

    pairs = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        embodiment, _, task = item.partition(":")
        if (embodiment, task) not in TASKS:
            known = ", ".join(f"{e}:{t}" for e, t in TASKS)
            raise ConfigError(f"--tasks {item!r}: not a built-in sim task; choose from {known}")
        pairs.append((embodiment, task))
    return tuple(pairs)


def tasks_of(datasets: Sequence) -> tuple[tuple[str, str], ...]:
    """The sim tasks a config's datasets were collected from (their meta/morphformer.json), in order."""
    from morphformer.data.dataset import SIDECAR, recorded_sidecar

    pairs: list[tuple[str, str]] = []
    for spec in datasets:
        meta = recorded_sidecar(Path(spec.root).expanduser() if spec.root else None)
        if not meta:
            raise ConfigError(
                f"dataset {spec.repo_id!r} was not recorded by `morphformer collect` (no {SIDECAR}), "
                "so its sim task is unknown; name the tasks with --tasks embodiment:task,..."
            )
        if (meta["embodiment"], meta["task"]) not in pairs:
            pairs.append((meta["embodiment"], meta["task"]))
    return tuple(pairs)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.allow_abbrev = False  # as `train`: any other --field=value overrides the config
    parser.epilog = "Any other --field=value overrides the config, e.g. --model.vision.image_size=96."
    parser.add_argument("--config", required=True, help="a preset or config file: the model's vision tower size")
    parser.add_argument(
        "--out", type=Path, help="safetensors file to write the tower to (default: the config's init_vision)"
    )
    parser.add_argument("--tasks", default="", help="embodiment:task,... (default: the config's datasets' tasks)")
    parser.add_argument("--scenes", type=int, default=1000, help="rendered training layouts per task")
    parser.add_argument("--heldout", type=int, default=100, help="held-out layouts per task (seeds 0..)")
    parser.add_argument("--steps", type=int, default=2000, help="optimizer steps (default 2000)")
    parser.add_argument("--frames", default="", help="recorded image datasets (roots, comma-separated) to train on too")
    parser.add_argument("--frame-stride", type=int, default=4, help="every k-th frame of --frames")
    parser.add_argument("--seed", type=int, default=0, help="scenes and initialisation (default 0)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true", help="print the report as one JSON line")


def parse_args(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    args, overrides = parser.parse_known_args(argv)
    args.overrides = overrides
    return args


def run(args: argparse.Namespace) -> int:
    from morphformer.train.presets import load_config

    config = load_config(args.config, args.overrides)
    out = args.out or (Path(config.init_vision) if config.init_vision else None)
    if out is None:
        raise ConfigError(f"--out is required: the config {args.config} names no init_vision to write the tower to")
    plan = PretrainPlan(
        tasks=parse_tasks(args.tasks) if args.tasks else tasks_of(config.datasets),
        scenes=args.scenes,
        heldout=args.heldout,
        steps=args.steps,
        frames=tuple(filter(None, args.frames.split(","))),
        frame_stride=args.frame_stride,
        seed=args.seed,
    )
    tower, report = pretrain_vision(config.model.vision, plan, progress=not args.no_progress)
    save_tower(tower, out)
    report["out"] = str(out)
    if args.json:
        print(json.dumps(report))
    else:
        for name, errors in report["heldout"].items():
            print(
                f"{name}: held-out median xy error object {errors['object_xy_cm']} cm, target {errors['target_xy_cm']} cm"
            )
        print(f"tower written to {out} ({report['steps']} steps, {report['seconds']} s)")
    return 0
