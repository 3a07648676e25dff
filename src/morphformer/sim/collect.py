"""`morphformer collect`: scripted-expert demonstrations written as a LeRobotDataset v3.

Seeds are attempted in order (`--seed`, `--seed`+1, ...) and only successful episodes are kept,
in seed order, so the dataset depends on `--seed` and `--episodes` but never on `--workers`. The
default first seed, DEMO_SEED, keeps demonstrations off the scenes that evaluation trials use
(trial i: seed i, `morphformer eval`), so a default evaluation never replays a training scene.
Worker processes roll episodes out in memory; the parent is the only writer (LeRobot's writer is
single-process). The dataset is written into a hidden staging directory beside `--out` and
renamed onto `--out` only after `finalize()`, so an interrupted collect never leaves a dataset
that loads as complete. See docs/design/datasets.md.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing
import os
import shutil
import sys
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from itertools import islice
from pathlib import Path

import numpy as np

from morphformer.errors import SimError
from morphformer.sim import make_env, make_expert
from morphformer.sim.env import CAMERAS

STAGING_MARKER = ".partial-"  # staging dirs are `.<out name>.partial-<pid>` beside --out
SIDECAR = "meta/morphformer.json"  # how the dataset was made (LeRobot's info.json warns on extra keys)
DEMO_SEED = 1_000_000  # first demonstration seed; evaluation trials use seeds 0, 1, ... (disjoint scenes)


@dataclass(frozen=True)
class EnvSpec:
    """Everything a worker process needs to build its own env."""

    embodiment: str
    task: str
    image_size: int


@dataclass(frozen=True)
class Rollout:
    """One expert episode held in memory (T control steps).

    states: [T, J] float32, actions: [T, J] float32, images: camera -> [T, H, W, 3] uint8.
    """

    seed: int
    success: bool
    instruction: str
    states: np.ndarray
    actions: np.ndarray
    images: dict[str, np.ndarray]

    @property
    def num_frames(self) -> int:
        return len(self.actions)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--embodiment", required=True, help="built-in embodiment, e.g. panda (see `morphformer sim list`)")
    parser.add_argument("--task", required=True, help="task id of that embodiment, e.g. cube_in_bowl")
    parser.add_argument("--episodes", type=int, required=True, help="number of successful episodes to keep")
    parser.add_argument("--out", type=Path, required=True, help="dataset directory to create")
    parser.add_argument("--workers", type=int, default=1, help="processes rolling out episodes (default 1)")
    parser.add_argument("--seed", type=int, default=DEMO_SEED,
                        help=f"first episode seed; later attempts use seed+1, ... (default {DEMO_SEED}: evaluation uses 0, 1, ...)")  # fmt: skip
    parser.add_argument("--image-size", type=int, default=64, help="camera resolution in pixels (square)")
    parser.add_argument(
        "--max-attempts", type=int, default=None, help="give up after this many episodes (default 2*episodes+10)"
    )
    parser.add_argument("--repo-id", default=None, help="LeRobot repo id recorded in the dataset (default local/<out name>)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --out")
    parser.add_argument("--json", action="store_true", help="print a JSON summary as the last line")


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    _check_counts(args)
    out = args.out.expanduser().absolute()
    _check_output(out, args.overwrite)
    spec = EnvSpec(args.embodiment, args.task, args.image_size)
    max_attempts = args.max_attempts or 2 * args.episodes + 10
    staging = _make_staging_dir(out)
    try:
        env, joint_names, fps = _open_env(spec, args.seed)
        try:
            kept, attempts, frames = _collect_into(
                staging / "dataset", spec, env, joint_names, fps, args, max_attempts
            )
        finally:
            env.close()
        _publish(staging / "dataset", out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    summary = {
        "episodes": len(kept),
        "attempts": attempts,
        "expert_success_rate": len(kept) / attempts,
        "frames": frames,
        "seconds": round(time.perf_counter() - start, 3),
    }
    short = len(kept) < args.episodes
    if short:
        print(
            f"warning: only {len(kept)} of {args.episodes} episodes succeeded within --max-attempts "
            f"{max_attempts}; the dataset at {out} holds those",
            file=sys.stderr,
        )
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"wrote {out}: {summary['episodes']} episodes, {frames} frames "
            f"({summary['episodes']}/{attempts} expert successes) in {summary['seconds']:.1f} s"
        )
    return 1 if short else 0


# --- input checks ----------------------------------------------------------------------------


def _check_counts(args: argparse.Namespace) -> None:
    for flag, value in (("--episodes", args.episodes), ("--workers", args.workers)):
        if value < 1:
            raise SimError(f"{flag} must be at least 1, got {value}")
    if args.max_attempts is not None and args.max_attempts < args.episodes:
        raise SimError(f"--max-attempts {args.max_attempts} is below --episodes {args.episodes}; raise it")


def _check_output(out: Path, overwrite: bool) -> None:
    """Refuse outputs we must not touch; the real write test is making the staging dir."""
    if not out.exists():
        return
    if not out.is_dir():
        raise SimError(f"--out {out} is an existing file; choose a directory path")
    if not any(out.iterdir()):
        return
    if not overwrite:
        raise SimError(f"--out {out} exists and is not empty; pass --overwrite to replace it or choose another path")
    if not (out / "meta" / "info.json").is_file():
        raise SimError(
            f"--out {out} is not a LeRobot dataset (no meta/info.json); --overwrite only replaces datasets, "
            "remove the directory yourself or choose another path"
        )


def _open_env(spec: EnvSpec, seed: int):
    """Build the env and its expert once up front, so bad names fail before any work.

    Returns (env, joint_names, fps). The sim raises SimError for unknown embodiment/task pairs
    and embodiments without an expert.
    """
    env = make_env(spec.embodiment, spec.task, obs_mode="rgb", image_size=spec.image_size)
    try:
        env.reset(seed=seed)
        make_expert(env, seed)
    except BaseException:
        env.close()
        raise
    return env, list(env.unwrapped.embodiment.joint_names), round(env.metadata["render_fps"])


# --- rollouts --------------------------------------------------------------------------------


def rollout(env, seed: int) -> Rollout:
    """Run the scripted expert for one seeded episode, recording (observation, action) pairs."""
    obs, info = env.reset(seed=seed)
    expert = make_expert(env, seed)
    states, actions, images = [], [], {camera: [] for camera in CAMERAS}
    instruction = obs["task"]
    done = False
    while not done:
        action = np.asarray(expert.act(obs), dtype=np.float32)
        states.append(np.asarray(obs["state"], dtype=np.float32))
        actions.append(action)
        for camera in CAMERAS:
            images[camera].append(obs["images"][camera])
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return Rollout(
        seed=seed,
        success=bool(info["success"]),
        instruction=instruction,
        states=np.stack(states),
        actions=np.stack(actions),
        images={camera: np.stack(frames) for camera, frames in images.items()},
    )


_worker_env = None  # one env per worker process, built by _init_worker


def _init_worker(spec: EnvSpec) -> None:
    global _worker_env
    _worker_env = make_env(spec.embodiment, spec.task, obs_mode="rgb", image_size=spec.image_size)


def _worker_rollout(seed: int) -> Rollout:
    return rollout(_worker_env, seed)


def _rollouts(env, spec: EnvSpec, seeds: range, workers: int) -> Iterator[Rollout]:
    """Rollouts for `seeds`, yielded in seed order; at most 2 * workers episodes in flight."""
    if workers == 1:
        for seed in seeds:
            yield rollout(env, seed)
        return
    # spawn, not fork: a forked child would inherit the parent's rendering context.
    pool = ProcessPoolExecutor(workers, multiprocessing.get_context("spawn"), _init_worker, (spec,))
    try:
        queue = iter(seeds)
        pending = deque(pool.submit(_worker_rollout, seed) for seed in islice(queue, 2 * workers))
        while pending:
            result = pending.popleft().result()
            next_seed = next(queue, None)
            if next_seed is not None:
                pending.append(pool.submit(_worker_rollout, next_seed))
            yield result
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


# --- writing ---------------------------------------------------------------------------------


def dataset_features(joint_names: list[str], image_size: int) -> dict[str, dict]:
    """LeRobot feature spec: state and action [J] float32 named by joint, cameras as PNG images."""
    vector = {"dtype": "float32", "shape": (len(joint_names),), "names": list(joint_names)}
    image = {"dtype": "image", "shape": (image_size, image_size, 3), "names": ["height", "width", "channels"]}
    return {
        "observation.state": dict(vector),
        **{f"observation.images.{camera}": dict(image) for camera in CAMERAS},
        "action": dict(vector),
    }


def _collect_into(
    root: Path, spec: EnvSpec, env, joint_names: list[str], fps: int, args: argparse.Namespace, max_attempts: int
) -> tuple[list[int], int, int]:
    """Write successful rollouts into a new dataset at `root`. Returns (kept seeds, attempts, frames)."""
    # Imported here, not at the top: worker processes load this module and never need torch.
    import datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from tqdm import tqdm

    datasets.disable_progress_bars()  # one bar per saved episode otherwise; ours is the progress
    dataset = LeRobotDataset.create(
        repo_id=args.repo_id or f"local/{args.out.name}",
        fps=fps,
        features=dataset_features(joint_names, spec.image_size),
        root=root,
        robot_type=spec.embodiment,  # training binds the embodiment from this
        use_videos=False,
        video_backend="pyav",  # only read back; avoids probing torchcodec at create time
    )
    kept: list[int] = []
    attempts = frames = 0
    instruction = ""
    seeds = range(args.seed, args.seed + max_attempts)
    progress = tqdm(total=args.episodes, desc=f"collect {spec.embodiment}/{spec.task}", unit="ep", file=sys.stderr)
    episodes = _rollouts(env, spec, seeds, args.workers)
    try:
        for episode in episodes:
            attempts += 1
            if episode.success:
                _write_episode(dataset, episode)
                kept.append(episode.seed)
                frames += episode.num_frames
                instruction = episode.instruction
                progress.update(1)
            progress.set_postfix(attempts=attempts, success=f"{len(kept) / attempts:.0%}")
            if len(kept) == args.episodes:
                break
    except BaseException:
        # LeRobot flushes an unfinalized dataset when it is garbage-collected, which would recreate
        # files in the staging dir after run() removed it: flush now, while the dir still exists.
        with contextlib.suppress(Exception):
            dataset.finalize()
        raise
    finally:
        episodes.close()
        progress.close()
    dataset.finalize()
    if not kept:
        raise SimError(
            f"the {spec.embodiment} expert succeeded on none of {attempts} attempts at {spec.task} "
            f"(seeds {seeds.start}..{seeds.start + attempts - 1}); nothing was written"
        )
    sidecar = {
        "embodiment": spec.embodiment,
        "task": spec.task,
        "instruction": instruction,
        "image_size": spec.image_size,
        "fps": fps,
        "seeds": kept,
        "attempts": attempts,
        "expert_success_rate": len(kept) / attempts,
    }
    (root / SIDECAR).write_text(json.dumps(sidecar, indent=2) + "\n")
    return kept, attempts, frames


def _write_episode(dataset, episode: Rollout) -> None:
    for t in range(episode.num_frames):
        frame = {
            "observation.state": episode.states[t],
            "action": episode.actions[t],
            "task": episode.instruction,
        }
        for camera in CAMERAS:
            frame[f"observation.images.{camera}"] = episode.images[camera][t]
        dataset.add_frame(frame)
    dataset.save_episode()


# --- atomic publish --------------------------------------------------------------------------


def _make_staging_dir(out: Path) -> Path:
    """A fresh hidden sibling of `out`; also removes staging dirs left by killed collects."""
    parent = out.parent
    prefix = f".{out.name}{STAGING_MARKER}"
    try:
        parent.mkdir(parents=True, exist_ok=True)
        for stale in parent.glob(f"{prefix}*"):
            pid = stale.name.removeprefix(prefix)
            if pid.isdigit() and not _process_alive(int(pid)):
                shutil.rmtree(stale, ignore_errors=True)
        staging = parent / f"{prefix}{os.getpid()}"
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir()
    except OSError as err:
        raise SimError(f"--out {out}: cannot write there ({err.strerror}: {err.filename}); choose a writable location") from err
    return staging


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _publish(dataset_root: Path, out: Path) -> None:
    """Move the finished dataset onto `out` (checked by _check_output); the old one goes last."""
    previous = dataset_root.parent / "previous"
    if out.is_dir():
        out.rename(previous)  # empty, or a dataset that --overwrite allowed
    dataset_root.rename(out)
