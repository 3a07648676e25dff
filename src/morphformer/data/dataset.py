"""A LeRobot dataset bound to an embodiment: action chunks of horizon H, checked dims, raw samples.

`DatasetSpec` says where the data is (a local `root` or a hub `repo_id`), which embodiment it
drives, what its actions mean (`action_space`, data/actions.py), which column holds the
environment state (the CPU benchmark's state track) and how its cameras map to the model's image slots. `EmbodimentDataset` checks that the
dataset's state and action dims are the embodiment's action joints (by count, and by name when the
dataset names them) and gives each frame the chunk of its H next actions.

The chunk is exactly what LeRobot's `delta_timestamps={"action": [0, 1/fps, ...]}` returns (the
episode's last action repeated past its end; a test holds the two equal), but taken from the
action column held in memory ([N, J] float32): LeRobot's query decodes every column of the H rows,
camera images included, which made loading 5x slower than the training step at 64x64.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from morphformer.data.actions import COMMAND_MODE, ActionSpace
from morphformer.embodiment.core import Embodiment
from morphformer.errors import ConfigError, DatasetMismatchError

IMAGE_KEY_PREFIX = "observation.images."


@dataclass(frozen=True)
class DatasetSpec:
    """One training dataset. `cameras`: dataset camera name (without `observation.images.`) -> image slot;
    empty = every camera whose name is an image slot. `weight`: share in the mixture (summed per embodiment)."""

    repo_id: str
    embodiment: str
    root: str | None = None
    weight: float = 1.0
    action_joints: tuple[str, ...] | None = None
    cameras: dict[str, str] = field(default_factory=dict)
    state_key: str = "observation.state"
    action_key: str | tuple[str, ...] = "action"  # several keys: their columns concatenated
    check_joint_names: bool = True
    video_backend: str | None = None  # None: torchcodec when it loads, else pyav
    episode_fraction: float = 1.0  # train on this share of the episodes (the paper's DROID 1/8: 0.125)
    episode_seed: int = 0  # which episodes `episode_fraction` keeps: a fixed, seeded draw
    action_space: str = "absolute"  # "absolute" | "velocity" | "delta" (data/actions.py)
    absolute_joints: tuple[str, ...] | None = None  # dims `delta` keeps absolute (None: the grippers)
    env_state_key: str | None = None  # e.g. "observation.environment_state" (None: no environment state)

    @property
    def label(self) -> str:
        return self.root or self.repo_id


@functools.cache
def default_video_backend() -> str:
    """torchcodec needs system FFmpeg libraries; pyav (bundled FFmpeg) decodes everywhere."""
    try:
        importlib.import_module("torchcodec.decoders")
        return "torchcodec"
    except (ImportError, OSError, RuntimeError):
        return "pyav"


def select_episodes(total: int, fraction: float, seed: int) -> list[int] | None:
    """A fixed seeded subset of round(total * fraction) episode indices (sorted); None = all."""
    if not 0.0 < fraction <= 1.0:
        raise ConfigError(f"episode_fraction must be in (0, 1], got {fraction}")
    if fraction == 1.0:
        return None
    count = max(1, round(total * fraction))
    return sorted(int(i) for i in np.random.default_rng(seed).choice(total, size=count, replace=False))


@contextlib.contextmanager
def _quiet_datasets_log():
    """The `datasets` library logs a broken file's traceback (sometimes as a logging error) before it
    raises; the caller reports the error itself, in one line."""
    log = logging.getLogger("datasets")
    level, raise_exceptions = log.level, logging.raiseExceptions
    log.setLevel(logging.CRITICAL)
    logging.raiseExceptions = False  # a log call whose formatting fails prints nothing
    try:
        yield
    finally:
        log.setLevel(level)
        logging.raiseExceptions = raise_exceptions


def _reason(err: BaseException) -> str:
    """`Type: first line` of the innermost cause (the reader's own error says what is wrong)."""
    while err.__cause__ is not None or err.__context__ is not None:
        err = err.__cause__ or err.__context__
    return f"{type(err).__name__}: {next(iter(str(err).strip().splitlines()), '')}"


def feature_names(feature: dict) -> list[str] | None:
    names = feature.get("names")
    if isinstance(names, dict):  # {"motors": [...]} in older LeRobot datasets
        names = next(iter(names.values()), None)
    return list(names) if names else None


def column_keys(key: str | tuple[str, ...]) -> tuple[str, ...]:
    """An action column, or several concatenated in order (DROID: joint velocities + gripper position)."""
    return (key,) if isinstance(key, str) else tuple(key)


def _joint_key(name: str) -> str:
    return name.lower().removesuffix(".pos")


# `morphformer collect`'s record of how a dataset was made (meta/morphformer.json): its env's action mode
SIDECAR = "meta/morphformer.json"


def recorded_sidecar(root: Path | None) -> dict:
    """The dataset folder's `SIDECAR` as a mapping; {} for a dataset `morphformer collect` did not write."""
    sidecar = root / SIDECAR if root is not None else None
    return json.loads(sidecar.read_text()) if sidecar is not None and sidecar.is_file() else {}


def meta_root(spec: DatasetSpec) -> Path | None:
    return Path(spec.root).expanduser() if spec.root else None


def open_metadata(spec: DatasetSpec):
    """The dataset's LeRobotDatasetMetadata (its meta/ files only: features, tasks, episodes)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    root = meta_root(spec)
    if root is not None and not (root / "meta" / "info.json").is_file():
        raise ConfigError(
            f"dataset {spec.repo_id!r}: no LeRobot dataset at {root} (meta/info.json missing); "
            "record it with `morphformer collect` or `morphformer import`, or fix the dataset's root"
        )
    try:
        with _quiet_datasets_log():
            meta = LeRobotDatasetMetadata(spec.repo_id, root=root)
    except Exception as err:  # hub errors come in many types; the fix is the same
        if root is not None:  # a local dataset whose meta/ files do not read
            raise DatasetMismatchError(
                f"dataset {spec.label}: cannot read its meta/ files ({_reason(err)}); they are truncated or corrupt: "
                "record or download the dataset again"
            ) from None
        raise ConfigError(
            f"dataset {spec.repo_id!r}: cannot open it ({_reason(err)}); "
            "give a local root or check the hub id and your network"
        ) from err
    if meta.total_episodes < 1:  # LeRobot would look for the missing data files on the hub
        raise DatasetMismatchError(
            f"dataset {spec.label}: holds no episode (meta/info.json: total_episodes {meta.total_episodes}); "
            "record at least one episode"
        )
    return meta


def check_recorded_mode(spec: DatasetSpec, root: Path | None) -> None:
    """A dataset `morphformer collect` wrote says which action mode its env ran in: it must be the
    column `action_space` reads (velocities for `velocity`, position targets otherwise)."""
    recorded = recorded_sidecar(root).get("action_mode")
    if recorded is not None and recorded != COMMAND_MODE[spec.action_space]:
        raise DatasetMismatchError(
            f"dataset {spec.label}: its actions were recorded as {recorded!r} (meta/morphformer.json) but the "
            f"binding reads them as action_space={spec.action_space!r}; set action_space to match, or collect "
            f"again with --action-mode {COMMAND_MODE[spec.action_space]}"
        )


def check_features(spec: DatasetSpec, emb: Embodiment, features: dict) -> None:
    """The binding's columns exist, and state and action are the embodiment's action joints (by
    count, and by name where the dataset names them)."""
    if spec.env_state_key and spec.env_state_key not in features:
        raise DatasetMismatchError(
            f"dataset {spec.label}: no feature {spec.env_state_key!r} (has {', '.join(sorted(features))}); "
            "collect it with `morphformer collect` (it records observation.environment_state) or set env_state_key=null"
        )
    for field_name, keys in (("state_key", (spec.state_key,)), ("action_key", column_keys(spec.action_key))):
        missing = [k for k in keys if k not in features]
        if missing:
            raise DatasetMismatchError(
                f"dataset {spec.label}: no feature {missing[0]!r} (has {', '.join(sorted(features))}); set the dataset's {field_name}"
            )
        label = "+".join(keys)
        dims = sum(int(np.prod(features[k]["shape"])) for k in keys)
        if dims != emb.num_joints:
            raise DatasetMismatchError(
                f"dataset {spec.label}: {label!r} has {dims} dims but embodiment {emb.name!r} has "
                f"{emb.num_joints} action joints ({', '.join(emb.joint_names)}); bind the dataset to the "
                "embodiment it was recorded with, or choose matching action_joints"
            )
        names = [feature_names(features[k]) for k in keys]
        names = None if None in names else [n for part in names for n in part]
        if spec.check_joint_names and names and list(map(_joint_key, names)) != list(map(_joint_key, emb.joint_names)):
            raise DatasetMismatchError(
                f"dataset {spec.label}: {label!r} names {names} differ from embodiment {emb.name!r}'s action "
                f"joints {emb.joint_names}; reorder with action_joints or set check_joint_names=false"
            )


class EmbodimentDataset:
    """Raw samples `{"state": [J], "actions": [H, J] (as the model predicts them, `action_space`),
    "images": {camera: [3,h,w] float}, "task": str}` (+ `"environment_state": [E]` with `env_state_key`).

    Indexable and picklable (DataLoader workers); the transform to tensors is the caller's.
    """

    def __init__(self, spec: DatasetSpec, embodiment: Embodiment, horizon: int):
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        self.spec, self.embodiment, self.horizon = spec, embodiment, horizon
        self.action_space = ActionSpace.of(spec.action_space, embodiment, spec.absolute_joints)
        meta = open_metadata(spec)
        root = meta_root(spec)
        check_features(spec, embodiment, meta.features)
        check_recorded_mode(spec, root)
        self.episodes = select_episodes(meta.total_episodes, spec.episode_fraction, spec.episode_seed)
        action_keys = column_keys(spec.action_key)
        keys = [spec.state_key, *action_keys, "episode_index", "task_index"] + (
            [spec.env_state_key] if spec.env_state_key else []
        )
        try:  # a truncated or garbled data file fails here, in pyarrow/datasets, with many error types
            with _quiet_datasets_log():
                self.lerobot = LeRobotDataset(
                    spec.repo_id,
                    root=root,
                    episodes=self.episodes,
                    video_backend=spec.video_backend or default_video_backend(),
                )
                # one slice formats whole columns at once; np.stack over a column iterates rows (65x slower)
                arrays = self.lerobot.hf_dataset.select_columns(keys).with_format("numpy")[:]
        except Exception as err:
            fix = (
                "a parquet file under data/ is truncated or corrupt: record or download the dataset again"
                if root is not None
                else "check the hub id and your network, or give a local root"
            )
            raise DatasetMismatchError(
                f"dataset {spec.label}: cannot read its data files ({_reason(err)}); {fix}"
            ) from None
        n = len(arrays["episode_index"])
        if n == 0:
            raise DatasetMismatchError(f"dataset {spec.label}: has no frames; record at least one episode")
        # [N, D]; a feature of shape (1,) comes back as one scalar per frame (a one-joint robot)
        self._states = arrays[spec.state_key].astype(np.float32).reshape(n, -1)
        self._actions = np.concatenate([arrays[k].astype(np.float32).reshape(n, -1) for k in action_keys], axis=1)
        self._env_states = (
            arrays[spec.env_state_key].astype(np.float32).reshape(n, -1) if spec.env_state_key else None
        )  # [N, E]
        self._task_index = arrays["task_index"].reshape(-1)
        self._task_names = {int(i): str(task) for task, i in meta.tasks["task_index"].items()}
        episode = arrays["episode_index"].reshape(-1)
        self.cameras = [k.removeprefix(IMAGE_KEY_PREFIX) for k in meta.camera_keys]
        self._check_finite()
        starts = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]])
        lengths = np.diff(np.r_[starts, len(episode)])
        self._episode_last = np.repeat(starts + lengths - 1, lengths)  # [N] last row of each row's episode

    def _check_finite(self) -> None:
        """NaN/inf in any column the run reads (state, actions, environment state) is refused when
        the dataset opens, before the run folder is written: the state reaches the model only as
        prompt bins (NaN would silently become the top bin), and an action would be caught only at
        its batch."""
        columns = [(self.spec.state_key, self._states), ("+".join(column_keys(self.spec.action_key)), self._actions)]
        if self._env_states is not None:
            columns.append((self.spec.env_state_key, self._env_states))
        for key, values in columns:
            bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
            if len(bad):
                frame = int(bad[0])
                raise DatasetMismatchError(
                    f"dataset {self.spec.label}: non-finite {key!r} values in {len(bad)} frame(s), the first is frame {frame} "
                    f"({values[frame].tolist()}); fix or drop those frames"
                )

    def __len__(self) -> int:
        return len(self.lerobot)

    @property
    def tasks(self) -> list[str]:
        return [str(t) for t in self.lerobot.meta.tasks.index]

    @property
    def env_state_dim(self) -> int:
        return 0 if self._env_states is None else self._env_states.shape[1]

    def statistics_arrays(self) -> dict[str, np.ndarray]:
        """What normalisation statistics are computed over (parquet columns only, no image decoding):
        "state" [N, J], "action" [N * H, J] every chunk entry as the model predicts it (for
        `absolute`/`velocity` the action column itself, [N, J]), "env_state" [N, E] if the binding has one."""
        if self.action_space.kind == "delta":
            chunks = self.action_chunks(np.arange(len(self._actions)))
            actions = self.action_space.to_model(chunks, self._states).reshape(-1, self._actions.shape[1])
        else:
            actions = self._actions
        out = {"state": self._states, "action": actions}
        if self._env_states is not None:
            out["env_state"] = self._env_states
        return out

    def action_chunks(self, index: np.ndarray) -> np.ndarray:
        """Dataset actions of frames i .. i+H-1 for each i in `index` [n], clamped to each episode's last frame -> [n, H, J]."""
        rows = np.minimum(index[:, None] + np.arange(self.horizon), self._episode_last[index][:, None])
        return self._actions[rows]

    def __getitem__(self, index: int) -> dict:
        state = self._states[index]
        # Only camera frames need LeRobot's row query (it decodes every column); the rest is held in memory.
        item = self.lerobot[index] if self.cameras else {}
        sample = {
            "state": state,
            "actions": self.action_space.to_model(self.action_chunks(np.array([index]))[0], state),
            "images": {cam: item[IMAGE_KEY_PREFIX + cam] for cam in self.cameras},
            "task": self._task_names[int(self._task_index[index])],
        }
        if self._env_states is not None:
            sample["environment_state"] = self._env_states[index]
        return sample
