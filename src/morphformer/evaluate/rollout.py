"""Seeded closed-loop trials of a policy in simulation (paper §Metrics).

- Trial i of a condition uses seed `base_seed + i`: the seed sets the initial conditions
  (object placement), so two runs with the same seeds see the same scenes.
- `num_envs` environments step side by side in one process; whenever some of them have run out
  of planned actions, ONE `policy.infer_batch` call plans for all of them together.
- A chunk `[H, J]` is executed open-loop for `replan_steps` steps (<= H), then the policy
  replans from the newest observation (receding horizon, as pi0.5 is deployed).
- `workers` processes split the seeds; each builds its own policy from a picklable loader
  (`eval --ray`: as many Ray actors, evaluate/ray_eval.py, on the same `shards`).
"""

from __future__ import annotations

import csv
import json
import multiprocessing
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from morphformer.errors import ConfigError
from morphformer.evaluate.stats import SuccessRate, success_rate

Condition = tuple[str, str]  # (embodiment, task)
PROGRESS_FIELDS = ("max_lift", "min_target_distance", "start_target_distance")  # env info keys, m
TRIAL_FIELDS = ("seed", "success", "time_to_success", "steps", *PROGRESS_FIELDS)
LIFT_HEIGHT = 0.03  # m: an object raised this far above its start was picked up, not pushed or tipped


class ChunkPolicy(Protocol):
    """What a rollout needs of a policy (a trained `morphformer.policy.RobotPolicy`, or a test
    double): action chunks `[b, H, J]` in robot units for a batch of env observations
    (`{"state", "images", "task"}` dicts). Optional: `command_mode(embodiment)`
    ("absolute" | "velocity", the env's action mode; default the env's own) and `reads_images`
    (False: the env runs without cameras)."""

    def infer_batch(self, observations: Sequence[Mapping[str, Any]]) -> Any: ...


PolicyLoader = Callable[[str], ChunkPolicy]  # embodiment name -> policy; picklable for workers > 1
# (embodiment, task, config, policy) -> a function that builds one env of the condition. Envs follow
# the built-in sim's convention (observations `{"state", "images", "task"}`, actions the policy's
# chunk rows, `info["success"]`); `sim_env_factory` gives the built-in tasks', and
# `morphformer.evaluate.gym_env.GymEnvs` any gymnasium env's through an adapter. Picklable for workers > 1.
EnvSource = Callable[[str, str, "RolloutConfig", ChunkPolicy], Callable[[], Any]]


@dataclass(frozen=True)
class RolloutConfig:
    """How trials run; `max_steps=None` leaves the episode length to the env's own time limit."""

    trials: int = 300
    base_seed: int = 0
    replan_steps: int = 8
    num_envs: int = 8
    workers: int = 1
    obs_mode: str = "rgb"
    image_size: int = 64
    max_steps: int | None = None
    videos: int = 0  # GIFs of the first `videos` trials of each condition, into video_dir
    video_dir: Path | None = None  # None: no videos

    def __post_init__(self) -> None:
        for name in ("trials", "replan_steps", "num_envs", "workers", "image_size"):
            if getattr(self, name) < 1:
                raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(self, name)}")
        if self.base_seed < 0:
            raise ConfigError(f"--seed must be >= 0, got {self.base_seed}; trial i uses seed SEED+i")
        if self.max_steps is not None and self.max_steps < 1:
            raise ConfigError(f"--max-steps must be >= 1 (or left out for the task's time limit), got {self.max_steps}")
        if self.videos < 0:
            raise ConfigError(f"--videos must be >= 0, got {self.videos}")

    def seeds(self) -> list[int]:
        return list(range(self.base_seed, self.base_seed + self.trials))


@dataclass(frozen=True)
class TrialResult:
    seed: int
    success: bool
    time_to_success: float | None  # seconds of sim time, from info["time_to_success"]
    steps: int  # env steps taken before the episode ended
    # How far the trial got (None where the env does not report it), in m: the object's highest
    # lift above its start, its closest approach to the target region (0 = inside) and its
    # distance from the target region at the start.
    max_lift: float | None = None
    min_target_distance: float | None = None
    start_target_distance: float | None = None


@dataclass(frozen=True)
class TaskResult:
    """All trials of one (embodiment, task), sorted by seed."""

    embodiment: str
    task: str
    trials: tuple[TrialResult, ...]
    replan_steps: int

    @property
    def rate(self) -> SuccessRate:
        return success_rate([t.success for t in self.trials], [t.time_to_success for t in self.trials])

    @property
    def lift_rate(self) -> SuccessRate | None:
        """The share of trials that lifted the object >= LIFT_HEIGHT, with its Wilson interval
        (None when the env reports no lift)."""
        lifts = [t.max_lift for t in self.trials if t.max_lift is not None]
        return success_rate([lift >= LIFT_HEIGHT for lift in lifts]) if lifts else None

    def median(self, field: str) -> float | None:
        """Median over trials of a progress field (`PROGRESS_FIELDS`), None where none reports it."""
        values = [getattr(t, field) for t in self.trials if getattr(t, field) is not None]
        return float(np.median(values)) if values else None

    def progress(self) -> tuple[SuccessRate, float, float] | None:
        """(lift_rate, median closest approach to the target, median start distance; m), or None
        where the env does not report all three."""
        lifted, closest, start = (
            self.lift_rate,
            self.median("min_target_distance"),
            self.median("start_target_distance"),
        )
        return None if lifted is None or closest is None or start is None else (lifted, closest, start)

    def summary(self) -> dict[str, Any]:
        lifted = self.lift_rate
        progress = {
            "lifted": None if lifted is None else lifted.to_dict(),  # its "sr" is the share of trials that lifted
            "lift_height_m": LIFT_HEIGHT,
            "median_closest_approach_m": self.median("min_target_distance"),
            "median_start_distance_m": self.median("start_target_distance"),
        }
        return {
            "embodiment": self.embodiment,
            "task": self.task,
            "replan_steps": self.replan_steps,
            **self.rate.to_dict(),
            "progress": progress,
        }

    def save(self, out_dir: str | Path) -> tuple[Path, Path]:
        """Per-trial results as `trials_<embodiment>_<task>.csv` and `.json` under out_dir."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        stem = out_dir / f"trials_{self.embodiment}_{self.task}"
        csv_path, json_path = stem.with_suffix(".csv"), stem.with_suffix(".json")
        with csv_path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=TRIAL_FIELDS)
            writer.writeheader()
            writer.writerows(asdict(t) for t in self.trials)
        json_path.write_text(
            json.dumps({**self.summary(), "per_trial": [asdict(t) for t in self.trials]}, indent=1) + "\n"
        )
        return csv_path, json_path

    @classmethod
    def load(cls, json_path: str | Path) -> TaskResult:
        """The inverse of `save`: a `trials_<embodiment>_<task>.json` file -> TaskResult."""
        try:
            data = json.loads(Path(json_path).read_text())
            trials = tuple(TrialResult(**trial) for trial in data["per_trial"])
            return cls(data["embodiment"], data["task"], trials, data["replan_steps"])
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise ConfigError(f"{json_path}: not a per-trial results file of `morphformer eval` ({err})") from err


@dataclass
class _Slot:
    """One env running one trial at a time."""

    env: Any
    seed: int = -1
    obs: Any = None
    plan: deque = field(default_factory=deque)
    steps: int = 0
    success: bool = False
    time_to_success: float | None = None
    frames: list[np.ndarray] | None = None

    def start(self, seed: int, record: bool) -> None:
        self.seed, self.steps, self.success, self.time_to_success = seed, 0, False, None
        self.plan.clear()
        self.obs, _ = self.env.reset(seed=seed)
        self.frames = [self.frame()] if record else None

    def frame(self) -> np.ndarray:
        """All cameras of the observation side by side: [H, W * cameras, 3] uint8; without cameras
        (state mode) the env's own render of its scene camera."""
        images = self.obs.get("images") or {}
        if not images:
            frame = self.env.render()
            if frame is None:
                raise ConfigError("rollout videos need camera images or an env that renders (render_mode='rgb_array')")
            return frame
        return np.concatenate([np.asarray(image) for image in images.values()], axis=1)


def _save_gif(frames: Sequence[np.ndarray], path: Path, fps: int = 15) -> None:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(frame) for frame in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)


def _plan(policy: ChunkPolicy, slots: Sequence[_Slot], replan_steps: int) -> None:
    """One batched inference for every slot without planned actions."""
    chunks = np.asarray(policy.infer_batch([slot.obs for slot in slots]), dtype=np.float32)
    if chunks.ndim != 3 or chunks.shape[0] != len(slots):
        raise RuntimeError(
            f"policy.infer_batch returned shape {chunks.shape} for {len(slots)} observations; expected [b, H, J]"
        )
    if replan_steps > chunks.shape[1]:
        raise ConfigError(f"--replan-steps {replan_steps} exceeds the policy's action horizon H={chunks.shape[1]}")
    for slot, chunk in zip(slots, chunks, strict=True):
        slot.plan.extend(chunk[:replan_steps])


def run_trials(
    policy: ChunkPolicy,
    make_env: Callable[[], Any],
    seeds: Sequence[int],
    replan_steps: int,
    num_envs: int,
    max_steps: int | None = None,
    record: Callable[[int], Path | None] = lambda seed: None,
) -> list[TrialResult]:
    """Runs one trial per seed over `min(num_envs, len(seeds))` envs; results sorted by seed.

    `record(seed)` names the GIF to write for that trial, or None for no video.
    """
    pending = deque(seeds)
    slots = [_Slot(make_env()) for _ in range(min(num_envs, len(pending)))]
    for slot in slots:
        seed = pending.popleft()
        slot.start(seed, record(seed) is not None)
    results: list[TrialResult] = []
    try:
        while slots:
            if empty := [slot for slot in slots if not slot.plan]:
                _plan(policy, empty, replan_steps)
            for slot in list(slots):
                slot.obs, _, terminated, truncated, info = slot.env.step(slot.plan.popleft())
                slot.steps += 1
                if slot.frames is not None:
                    slot.frames.append(slot.frame())
                if info.get("success") and not slot.success:
                    slot.success = True
                    slot.time_to_success = info.get("time_to_success")
                if not (terminated or truncated or (max_steps is not None and slot.steps >= max_steps)):
                    continue
                time = None if slot.time_to_success is None else float(slot.time_to_success)
                progress = [None if info.get(k) is None else float(info[k]) for k in PROGRESS_FIELDS]
                results.append(TrialResult(slot.seed, slot.success, time, slot.steps, *progress))
                if slot.frames is not None:
                    _save_gif(slot.frames, record(slot.seed))
                if pending:
                    seed = pending.popleft()
                    slot.start(seed, record(seed) is not None)
                else:
                    slot.env.close()
                    slots.remove(slot)
    finally:
        for slot in slots:
            slot.env.close()
    return sorted(results, key=lambda r: r.seed)


def sim_env_factory(embodiment: str, task: str, config: RolloutConfig, policy: ChunkPolicy) -> Callable[[], Any]:
    """Envs that take the policy's commands (`command_mode`: joint velocities or position targets) and
    render only for a policy that reads images (a state-track policy runs the env in state mode)."""
    from morphformer.sim import make_env

    action_mode = policy.command_mode(embodiment) if hasattr(policy, "command_mode") else None
    obs_mode = config.obs_mode if getattr(policy, "reads_images", True) else "state"
    return lambda: make_env(embodiment, task, obs_mode=obs_mode, image_size=config.image_size, action_mode=action_mode)


def _seed_sampling(seed: int) -> None:
    """Policies draw their sampling noise (flow-matching x_1) from the global RNGs: seeding them
    per shard of seeds makes a run reproducible for given seeds, num_envs and workers, whichever
    worker process runs the shard and whatever ran before in it."""
    import torch

    torch.manual_seed(seed)
    np.random.seed(seed)


def trials_in_process(
    policy: ChunkPolicy,
    condition: Condition,
    seeds: Sequence[int],
    config: RolloutConfig,
    envs: EnvSource = sim_env_factory,
) -> list[TrialResult]:
    """One shard of seeds in this process. Its results depend on the policy, the seeds and the
    config, not on which process runs it or what ran there before (the sampling noise is seeded
    from the shard's first seed): a caller that keeps its shards fixed (the study runner's blocks)
    may run them in any process and order, and resume between them."""
    embodiment, task = condition
    first_video_seed = config.base_seed + config.videos

    def record(seed: int) -> Path | None:
        if seed >= first_video_seed or config.video_dir is None:
            return None
        return Path(config.video_dir) / f"{embodiment}_{task}_seed{seed}.gif"

    _seed_sampling(seeds[0])
    make_env = envs(embodiment, task, config, policy)
    return run_trials(policy, make_env, seeds, config.replan_steps, config.num_envs, config.max_steps, record)


def _worker(
    loader: PolicyLoader, condition: Condition, seeds: Sequence[int], config: RolloutConfig, envs: EnvSource
) -> list[TrialResult]:
    import torch

    torch.set_num_threads(1)  # workers share the cores; one intra-op thread each
    return trials_in_process(loader(condition[0]), condition, seeds, config, envs)


def evaluate_policy(
    policy: ChunkPolicy | PolicyLoader,
    conditions: Sequence[Condition],
    config: RolloutConfig = RolloutConfig(),
    envs: EnvSource = sim_env_factory,
) -> dict[Condition, TaskResult]:
    """Runs `config.trials` seeded trials of each (embodiment, task) in the envs `envs` builds (by
    default the built-in sim's); the trainer's periodic evaluation hook, `morphformer eval` and
    `evaluate_env` (any gymnasium env) all call this.

    `policy` is a policy object (used for every condition; workers must be 1) or a loader
    `embodiment -> policy` (called once per condition and worker process).
    """
    is_loader = not hasattr(policy, "infer_batch")
    if config.workers > 1 and not is_loader:
        raise ConfigError("workers > 1 needs a picklable policy loader (embodiment -> policy), not a policy object")
    seeds = config.seeds()
    if config.workers == 1:
        policies: dict[str, ChunkPolicy] = {}
        trials = {}
        for condition in conditions:
            if is_loader and condition[0] not in policies:
                policies[condition[0]] = policy(condition[0])
            trials[condition] = trials_in_process(
                policies[condition[0]] if is_loader else policy, condition, seeds, config, envs
            )
    else:
        pool = ProcessPoolExecutor(config.workers, mp_context=multiprocessing.get_context("spawn"))
        try:
            futures = [
                (c, pool.submit(_worker, policy, c, shard, config, envs)) for c, shard in shards(conditions, config)
            ]
            trials = {c: [] for c in conditions}
            for c, future in futures:
                trials[c].extend(future.result())
        finally:  # stopped (Ctrl-C, SIGTERM) or failed: the shards not started yet are not run
            pool.shutdown(wait=True, cancel_futures=True)
    return task_results(trials, config.replan_steps)


def shards(conditions: Sequence[Condition], config: RolloutConfig) -> list[tuple[Condition, list[int]]]:
    """The (condition, seeds) pieces that `config.workers` workers split the trials into. The results
    depend on them (each piece seeds its sampling from its first seed), not on where each runs."""
    split = np.array_split(config.seeds(), config.workers)
    return [(c, shard.tolist()) for c in conditions for shard in split if len(shard)]


def task_results(trials: Mapping[Condition, Sequence[TrialResult]], replan_steps: int) -> dict[Condition, TaskResult]:
    """Each condition's trials, sorted by seed, in the order of `trials`."""
    return {
        c: TaskResult(c[0], c[1], tuple(sorted(results, key=lambda r: r.seed)), replan_steps)
        for c, results in trials.items()
    }
