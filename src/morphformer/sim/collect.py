"""`morphformer collect`: scripted-expert demonstrations written as a LeRobotDataset v3.

In code: `collect(CollectConfig(...))`; the command only parses its flags into that config.

Seeds are attempted in order (`--seed`, `--seed`+1, ...) and only successful episodes are kept,
in seed order, so the dataset depends on `--seed` and `--episodes` but never on `--workers`. The
default first seed, DEMO_SEED, keeps demonstrations off the scenes that evaluation trials use
(trial i: seed i, `morphformer eval`), so a default evaluation never replays a training scene.
Worker processes roll episodes out in memory; the parent is the only writer (LeRobot's writer is
single-process). The dataset is written atomically (data/writer.py: staged beside `--out`,
renamed onto it once finalised), so an interrupted collect never leaves a dataset that loads as
complete. The `action` column holds the expert's actions in the env's action mode
(`--action-mode`, default the rig's: joint velocities for the Panda). With `--action-noise` the
executed actions carry DART noise while the recorded labels stay the expert's clean actions at the
states it visited. See docs/design/datasets.md.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import multiprocessing
import sys
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from itertools import islice
from pathlib import Path

import numpy as np

from morphformer.data.dataset import SIDECAR  # how the dataset was made (LeRobot's info.json warns on extra keys)
from morphformer.data.writer import add_episode, create_dataset, image_feature, staged_dataset, vector_feature
from morphformer.errors import MorphformerError, SimError
from morphformer.sim import make_env, make_expert
from morphformer.sim.derive import rig_for
from morphformer.sim.env import ACTION_MODES, CAMERAS, ENV_STATE_NAMES, OBS_MODES

DEMO_SEED = 1_000_000  # first demonstration seed; evaluation trials use seeds 0, 1, ... (disjoint scenes)
NOISE_STREAM = 0xDA27  # DART noise of episode `seed` comes from default_rng([seed, NOISE_STREAM])


@dataclass(frozen=True)
class EnvSpec:
    """Everything a worker process needs to build its own env."""

    embodiment: str
    task: str
    image_size: int
    obs_mode: str = "rgb"  # "state": no cameras rendered or recorded
    action_mode: str | None = None  # None: the rig's
    action_noise: float = 0.0  # rad, DART noise on the executed arm-joint targets

    def make_env(self):
        return make_env(
            self.embodiment, self.task, obs_mode=self.obs_mode, image_size=self.image_size, action_mode=self.action_mode
        )


@dataclass(frozen=True)
class Rollout:
    """One expert episode held in memory (T control steps).

    states: [T, J] float32, env_states: [T, 14] float32 (ENV_STATE_NAMES), actions: [T, J] float32
    the expert's clean actions (the labels), executed: [T, J] float32 what was stepped (actions plus
    DART noise), images: camera -> [T, H, W, 3] uint8 (empty in state mode).
    """

    seed: int
    success: bool
    instruction: str
    states: np.ndarray
    env_states: np.ndarray
    actions: np.ndarray
    executed: np.ndarray
    images: dict[str, np.ndarray]

    @property
    def num_frames(self) -> int:
        return len(self.actions)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--embodiment", required=True, help="built-in embodiment, e.g. panda (see `morphformer sim list`)"
    )
    parser.add_argument("--task", required=True, help="task id of that embodiment, e.g. cube_in_bowl")
    parser.add_argument("--episodes", type=int, required=True, help="number of successful episodes to keep")
    parser.add_argument("--out", type=Path, required=True, help="dataset directory to create")
    parser.add_argument("--workers", type=int, default=1, help="processes rolling out episodes (default 1)")
    parser.add_argument(
        "--seed",
        type=int,
        default=DEMO_SEED,
        help=f"first episode seed; later attempts use seed+1, ... (default {DEMO_SEED}: evaluation uses 0, 1, ...)",
    )
    parser.add_argument(
        "--obs-mode",
        choices=OBS_MODES,
        default="rgb",
        help="rgb: record both cameras (default); state: no camera features (much faster)",
    )
    parser.add_argument("--image-size", type=int, default=64, help="camera resolution in pixels (square; rgb only)")
    parser.add_argument(
        "--action-mode",
        choices=ACTION_MODES,
        default=None,
        help="what the action column holds: absolute joint targets or arm joint velocities (default: the rig's)",
    )
    parser.add_argument(
        "--action-noise",
        type=float,
        default=None,
        metavar="SIGMA",
        help="DART: std (rad) of Gaussian noise on the executed arm-joint targets (velocity mode: "
        "SIGMA x control rate rad/s); labels stay clean (default: the rig's)",
    )
    parser.add_argument(
        "--max-attempts", type=int, default=None, help="give up after this many episodes (default 2*episodes+10)"
    )
    parser.add_argument(
        "--repo-id", default=None, help="LeRobot repo id recorded in the dataset (default local/<out name>)"
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --out")
    parser.add_argument("--json", action="store_true", help="print a JSON summary as the last line")


@dataclass(frozen=True)
class CollectConfig:
    """One collection; the fields are `morphformer collect`'s flags (see `add_arguments`), and the
    checks that need no env or filesystem run here, with the flags' names in their messages."""

    embodiment: str
    task: str
    episodes: int  # successful episodes to keep
    out: Path  # dataset directory to create
    workers: int = 1
    seed: int = DEMO_SEED  # first episode seed; later attempts use seed+1, ...
    obs_mode: str = "rgb"
    image_size: int = 64
    action_mode: str | None = None  # None: the rig's
    action_noise: float | None = None  # None: the rig's
    max_attempts: int | None = None  # None: 2 * episodes + 10
    repo_id: str | None = None  # None: local/<out name>
    overwrite: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))
        for flag, value in (("--episodes", self.episodes), ("--workers", self.workers)):
            if value < 1:
                raise SimError(f"{flag} must be at least 1, got {value}")
        if self.max_attempts is not None and self.max_attempts < self.episodes:
            raise SimError(f"--max-attempts {self.max_attempts} is below --episodes {self.episodes}; raise it")
        if self.seed < 0:
            raise SimError(f"--seed {self.seed}: seeds must be >= 0; give 0 or a positive integer")
        if self.action_noise is not None and not (np.isfinite(self.action_noise) and self.action_noise >= 0):
            raise SimError(f"--action-noise {self.action_noise}: give a standard deviation >= 0 (rad)")

    @property
    def attempt_limit(self) -> int:
        return self.max_attempts or 2 * self.episodes + 10


@dataclass(frozen=True)
class CollectResult:
    """What `collect` wrote: `episodes` successful ones of the `requested`, out of `attempts`."""

    out: Path  # absolute
    requested: int
    episodes: int
    attempts: int
    frames: int
    seconds: float

    @property
    def short(self) -> bool:
        """The expert fell short within the attempt limit; the dataset holds what succeeded."""
        return self.episodes < self.requested

    def summary(self) -> dict[str, float]:
        """The `--json` summary."""
        return {
            "episodes": self.episodes,
            "attempts": self.attempts,
            "expert_success_rate": self.episodes / self.attempts,
            "frames": self.frames,
            "seconds": self.seconds,
        }


def collect(config: CollectConfig) -> CollectResult:
    """Collect and publish the dataset at `config.out`; raises SimError on bad input or when the
    expert succeeds on no attempt. Falling short of `config.episodes` is no error (`result.short`)."""
    start = time.perf_counter()
    out = config.out.expanduser().absolute()
    with staged_dataset(out, config.overwrite) as root:
        spec = _env_spec(config)
        env, joint_names, fps = _open_env(spec, config.seed)
        spec = dataclasses.replace(spec, action_mode=env.action_mode)  # the sidecar names the mode used
        try:
            kept, attempts, frames = _collect_into(root, spec, env, joint_names, fps, config)
        finally:
            env.close()
    return CollectResult(out, config.episodes, len(kept), attempts, frames, round(time.perf_counter() - start, 3))


def run(args: argparse.Namespace) -> int:
    config = CollectConfig(**{field.name: getattr(args, field.name) for field in dataclasses.fields(CollectConfig)})
    result = collect(config)
    if result.short:
        print(
            f"warning: only {result.episodes} of {config.episodes} episodes succeeded within --max-attempts "
            f"{config.attempt_limit}; the dataset at {result.out} holds those",
            file=sys.stderr,
        )
    if args.json:
        print(json.dumps(result.summary()))
    else:
        print(
            f"wrote {result.out}: {result.episodes} episodes, {result.frames} frames "
            f"({result.episodes}/{result.attempts} expert successes) in {result.seconds:.1f} s"
        )
    return 1 if result.short else 0


# --- input checks ----------------------------------------------------------------------------


def _env_spec(config: CollectConfig) -> EnvSpec:
    """The env to collect in; the DART noise defaults to the rig's (an unknown embodiment has no
    rig, and fails with its own error when the env is built)."""
    noise = config.action_noise
    if noise is None:
        try:
            noise = rig_for(config.embodiment).action_noise
        except MorphformerError:
            noise = 0.0
    return EnvSpec(config.embodiment, config.task, config.image_size, config.obs_mode, config.action_mode, float(noise))


def _open_env(spec: EnvSpec, seed: int):
    """Build the env and its expert once up front, so bad names fail before any work.

    Returns (env, joint_names, fps). The sim raises SimError for unknown embodiment/task pairs
    and embodiments without an expert.
    """
    env = spec.make_env()
    try:
        env.reset(seed=seed)
        make_expert(env, seed)
    except BaseException:
        env.close()
        raise
    return env, list(env.unwrapped.embodiment.joint_names), round(env.unwrapped.control_hz)


# --- rollouts --------------------------------------------------------------------------------


def dart_scale(env, action_noise: float) -> np.ndarray:
    """[J] std of the DART noise in the env's action units: `action_noise` rad on the arm joints'
    targets, i.e. x control_hz rad/s in velocity mode (both offset the commanded target by the same
    amount); 0 on the grippers (open/close is not worth perturbing)."""
    base = env.unwrapped
    per_unit = base.control_hz if base.action_mode == "velocity" else 1.0
    return action_noise * per_unit * base._arm_mask


def rollout(env, seed: int, action_noise: float = 0.0) -> Rollout:
    """Run the scripted expert for one seeded episode, recording (observation, clean action) pairs
    while stepping the action plus DART noise (seeded by `seed`, see `dart_scale`)."""
    obs, info = env.reset(seed=seed)
    expert = make_expert(env, seed)
    scale, noise = dart_scale(env, action_noise), np.random.default_rng([seed, NOISE_STREAM])
    rows: dict[str, list] = {"states": [], "env_states": [], "actions": [], "executed": []}
    images = {camera: [] for camera in CAMERAS} if "images" in obs else {}
    instruction = obs["task"]
    done = False
    while not done:
        action = expert.action(obs)
        executed = (
            (action + noise.normal(0.0, 1.0, action.shape) * scale).astype(np.float32) if action_noise else action
        )
        for key, value in zip(rows, (obs["state"], obs["environment_state"], action, executed), strict=True):
            rows[key].append(np.asarray(value, dtype=np.float32))
        for camera in images:
            images[camera].append(obs["images"][camera])
        obs, _, terminated, truncated, info = env.step(executed)
        done = terminated or truncated
    return Rollout(
        seed=seed,
        success=bool(info["success"]),
        instruction=instruction,
        **{key: np.stack(values) for key, values in rows.items()},
        images={camera: np.stack(frames) for camera, frames in images.items()},
    )


_worker_env = None  # one env per worker process, built by _init_worker
_worker_noise = 0.0


def _init_worker(spec: EnvSpec) -> None:
    global _worker_env, _worker_noise
    _worker_env, _worker_noise = spec.make_env(), spec.action_noise


def _worker_rollout(seed: int) -> Rollout:
    return rollout(_worker_env, seed, _worker_noise)


def _rollouts(env, spec: EnvSpec, seeds: range, workers: int) -> Iterator[Rollout]:
    """Rollouts for `seeds`, yielded in seed order; at most 2 * workers episodes in flight."""
    if workers == 1:
        for seed in seeds:
            yield rollout(env, seed, spec.action_noise)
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


def dataset_features(joint_names: list[str], image_size: int | None) -> dict[str, dict]:
    """LeRobot feature spec: state and action [J] float32 named by joint, environment state [14]
    float32 (ENV_STATE_NAMES), cameras as PNG images unless `image_size` is None (state mode)."""
    cameras = CAMERAS if image_size is not None else ()
    return {
        "observation.state": vector_feature(joint_names),
        "observation.environment_state": vector_feature(list(ENV_STATE_NAMES)),
        **{f"observation.images.{camera}": image_feature(image_size, image_size) for camera in cameras},
        "action": vector_feature(joint_names),
    }


def _collect_into(
    root: Path, spec: EnvSpec, env, joint_names: list[str], fps: int, config: CollectConfig
) -> tuple[list[int], int, int]:
    """Write successful rollouts into a new dataset at `root`. Returns (kept seeds, attempts, frames)."""
    from morphformer.progress import progress_bar

    dataset = create_dataset(
        root,
        config.repo_id or f"local/{config.out.name}",
        fps,
        dataset_features(joint_names, spec.image_size if spec.obs_mode == "rgb" else None),
        robot_type=spec.embodiment,  # a record of the robot; training binds the config's `embodiment`
    )
    kept: list[int] = []
    attempts = frames = 0
    instruction = ""
    seeds = range(config.seed, config.seed + config.attempt_limit)
    progress = progress_bar(total=config.episodes, desc=f"collect {spec.embodiment}/{spec.task}", unit="ep")
    episodes = _rollouts(env, spec, seeds, config.workers)
    try:
        for episode in episodes:
            attempts += 1
            if episode.success:
                _write_episode(dataset, episode)
                kept.append(episode.seed)
                frames += episode.num_frames
                instruction = episode.instruction
                progress.update(1)
            # refresh=False: the bar redraws at its own interval (every 30 s in a log), not per attempt
            progress.set_postfix(attempts=attempts, success=f"{len(kept) / attempts:.0%}", refresh=False)
            if len(kept) == config.episodes:
                break
    except BaseException:
        # LeRobot flushes an unfinalized dataset when it is garbage-collected, which would recreate
        # files in the staging dir after collect() removed it: flush now, while the dir still exists.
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
        "obs_mode": spec.obs_mode,
        "image_size": spec.image_size if spec.obs_mode == "rgb" else None,
        "action_mode": spec.action_mode,
        "control_hz": env.unwrapped.control_hz,
        "action_noise": spec.action_noise,
        "fps": fps,
        "seeds": kept,
        "attempts": attempts,
        "expert_success_rate": len(kept) / attempts,
    }
    (root / SIDECAR).write_text(json.dumps(sidecar, indent=2) + "\n")
    return kept, attempts, frames


def _write_episode(dataset, episode: Rollout) -> None:
    columns = {
        "observation.state": episode.states,
        "observation.environment_state": episode.env_states,
        "action": episode.actions,
        **{f"observation.images.{camera}": frames for camera, frames in episode.images.items()},
    }
    add_episode(dataset, columns, episode.instruction)
