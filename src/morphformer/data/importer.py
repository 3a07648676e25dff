"""`morphformer import`: one's own recordings (arrays per episode) -> a LeRobot v3 dataset bound to
one's own URDF/MJCF, written atomically with LeRobot's writer (data/writer.py).

An episode is one `.npz` file (`--episodes FILE`, or a folder of them, in name order) holding
- `state` [T, J] and `action` [T, J] float: the robot's action joints in the embodiment's order
  (`morphformer embodiment show URDF` lists them; `--action-joints` picks and orders them);
- optionally `environment_state` [T, E] float (objects, targets: the state track's input);
- optionally `images.<camera>` [T, H, W, 3] uint8 per camera;
- `task`: the instruction, a string.

    import_recordings(ImportConfig("recordings/", "my_robot.urdf", "data/my_robot"))

Every episode is read and checked (dims against the embodiment, lengths, finite values, the same
features in all) before anything is written; a bad one is one line naming its file.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from morphformer.data.dataset import IMAGE_KEY_PREFIX, SIDECAR
from morphformer.data.writer import add_episode, create_dataset, image_feature, staged_dataset, vector_feature
from morphformer.errors import ConfigError, DatasetMismatchError

ENV_STATE_KEY = "observation.environment_state"
IMAGE_PREFIX = "images."  # npz keys `images.<camera>`


@dataclass(frozen=True)
class Recording:
    """One episode of T frames: state [T, J], action [T, J], environment_state [T, E] or None,
    images camera -> [T, H, W, 3] uint8, and its instruction."""

    source: str
    state: np.ndarray
    action: np.ndarray
    environment_state: np.ndarray | None
    images: dict[str, np.ndarray]
    task: str

    def columns(self) -> dict[str, np.ndarray]:
        """The dataset's features -> [T, ...] values."""
        out = {"observation.state": self.state, "action": self.action}
        if self.environment_state is not None:
            out[ENV_STATE_KEY] = self.environment_state
        return out | {IMAGE_KEY_PREFIX + camera: frames for camera, frames in self.images.items()}


def read_recording(path: Path, joint_names: tuple[str, ...]) -> Recording:
    """One .npz episode, checked against the robot's action joints."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError) as err:
        raise DatasetMismatchError(f"{path}: not a readable .npz episode ({err})") from None
    known = {"state", "action", "environment_state", "task"}
    unknown = sorted(k for k in arrays if k not in known and not k.startswith(IMAGE_PREFIX))
    missing = sorted({"state", "action", "task"} - set(arrays))
    if unknown or missing:
        problem = f"no {', '.join(missing)}" if missing else f"unknown keys {', '.join(unknown)}"
        raise DatasetMismatchError(
            f"{path}: {problem}; an episode holds state, action, task, optionally environment_state and images.<camera>"
        )
    frames = len(arrays["state"]) if arrays["state"].ndim else 0
    joints = len(joint_names)
    for key in ("state", "action", "environment_state"):
        if key not in arrays:
            continue
        values = arrays[key]
        if values.ndim != 2 or len(values) != frames or frames == 0:
            raise DatasetMismatchError(
                f"{path}: {key} has shape {values.shape}; expected [T, dims] with T={frames} > 0"
            )
        if key != "environment_state" and values.shape[1] != joints:
            raise DatasetMismatchError(
                f"{path}: {key} has {values.shape[1]} dims per frame but the embodiment has {joints} action joints "
                f"({', '.join(joint_names)}); record them in that order, or choose them with --action-joints"
            )
        if not np.isfinite(values).all():
            raise DatasetMismatchError(f"{path}: {key} has non-finite values; fix or drop those frames")
    images = {k.removeprefix(IMAGE_PREFIX): v for k, v in arrays.items() if k.startswith(IMAGE_PREFIX)}
    for camera, video in images.items():
        if video.dtype != np.uint8 or video.ndim != 4 or video.shape[0] != frames or video.shape[3] != 3:
            raise DatasetMismatchError(
                f"{path}: images.{camera} is {video.dtype} {video.shape}; expected uint8 [T={frames}, H, W, 3]"
            )
    task = arrays["task"]
    if task.ndim != 0 or task.dtype.kind != "U" or not str(task).strip():
        raise DatasetMismatchError(f"{path}: task must be one non-empty string (np.savez(..., task='pick the cube'))")
    return Recording(
        str(path),
        arrays["state"].astype(np.float32),
        arrays["action"].astype(np.float32),
        arrays["environment_state"].astype(np.float32) if "environment_state" in arrays else None,
        images,
        str(task),
    )


def episode_files(source: Path) -> list[Path]:
    if source.is_file():
        return [source]
    files = sorted(source.glob("*.npz")) if source.is_dir() else []
    if not files:
        raise ConfigError(f"--episodes {source}: no .npz episode file there; give one .npz or a folder of them")
    return files


def check_alike(recordings: list[Recording]) -> None:
    """Every episode has the features, dims and image sizes of the first (one dataset, one schema)."""

    def schema(r: Recording) -> dict:
        return {key: values.shape[1:] for key, values in r.columns().items()}

    first = schema(recordings[0])
    for recording in recordings[1:]:
        if schema(recording) != first:
            raise DatasetMismatchError(
                f"{recording.source}: features {schema(recording)} differ from {recordings[0].source}'s {first}; "
                "every episode needs the same keys and dims"
            )


@dataclass(frozen=True)
class ImportConfig:
    episodes: Path  # one .npz or a folder of them
    embodiment: str  # URDF/MJCF path or built-in name
    out: Path  # dataset directory to create
    fps: int = 10  # frames per second of the recordings
    action_joints: tuple[str, ...] | None = None  # None: the description's action joints, in its order
    repo_id: str | None = None  # None: local/<out name>
    overwrite: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "episodes", Path(self.episodes))
        object.__setattr__(self, "out", Path(self.out))
        if self.fps < 1:
            raise ConfigError(f"--fps must be >= 1, got {self.fps}")


@dataclass(frozen=True)
class ImportResult:
    out: Path  # absolute
    episodes: int
    frames: int
    env_state: bool  # the dataset has observation.environment_state

    def binding(self, config: ImportConfig) -> dict:
        """The dataset's entry of a training config's `datasets` list."""
        spec = {"repo_id": config.repo_id or f"local/{self.out.name}", "embodiment": config.embodiment}
        spec["root"] = str(config.out)
        if config.action_joints:
            spec["action_joints"] = list(config.action_joints)
        if self.env_state:
            spec["env_state_key"] = ENV_STATE_KEY
        return spec


def import_recordings(config: ImportConfig) -> ImportResult:
    """Reads and checks every episode, then writes the dataset at `config.out`."""
    from morphformer.embodiment import load_embodiment

    action_joints = list(config.action_joints) if config.action_joints else None
    embodiment = load_embodiment(config.embodiment, action_joints=action_joints)
    joints = tuple(embodiment.joint_names)
    recordings = [read_recording(path, joints) for path in episode_files(config.episodes)]
    check_alike(recordings)
    first = recordings[0]
    features = {"observation.state": vector_feature(list(joints)), "action": vector_feature(list(joints))}
    if first.environment_state is not None:
        features[ENV_STATE_KEY] = vector_feature([f"env_{i}" for i in range(first.environment_state.shape[1])])
    for camera, video in first.images.items():
        features[IMAGE_KEY_PREFIX + camera] = image_feature(*video.shape[1:3])
    out = config.out.expanduser().absolute()
    with staged_dataset(out, config.overwrite) as root:
        dataset = create_dataset(root, config.repo_id or f"local/{out.name}", config.fps, features, embodiment.name)
        for recording in recordings:
            add_episode(dataset, recording.columns(), recording.task)
        dataset.finalize()
        sidecar = {"source": "morphformer import", "embodiment": str(config.embodiment), "joint_names": list(joints)}
        (root / SIDECAR).write_text(json.dumps(sidecar, indent=2) + "\n")
    return ImportResult(
        out, len(recordings), sum(len(r.state) for r in recordings), first.environment_state is not None
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--episodes", type=Path, required=True, help="one .npz episode or a folder of them")
    parser.add_argument("--embodiment", required=True, help="the robot: a URDF/MJCF path (or a built-in name)")
    parser.add_argument("--out", type=Path, required=True, help="dataset directory to create")
    parser.add_argument("--fps", type=int, default=10, help="frames per second of the recordings (default 10)")
    parser.add_argument(
        "--action-joints", default=None, help="comma-separated joints the arrays hold, in their order (default: all)"
    )
    parser.add_argument(
        "--repo-id", default=None, help="LeRobot repo id recorded in the dataset (default local/<out name>)"
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --out")


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    joints = tuple(j.strip() for j in args.action_joints.split(",")) if args.action_joints else None
    config = ImportConfig(args.episodes, args.embodiment, args.out, args.fps, joints, args.repo_id, args.overwrite)
    result = import_recordings(config)
    print(
        f"wrote {result.out}: {result.episodes} episodes, {result.frames} frames in {time.perf_counter() - start:.1f} s"
    )
    print(f"bind it in a training config: datasets: [{json.dumps(result.binding(config))}]")
    return 0
