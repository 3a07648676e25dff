"""Writing LeRobot v3 datasets atomically, with LeRobot's own writer: `morphformer collect` (the
sim's expert) and `morphformer import` (one's own recordings) both write through here.

The dataset is built in a hidden staging directory beside `out` (`.<name>.partial-<pid>`) and
renamed onto `out` only once finalised, so an interrupted writer never leaves a dataset that loads
as complete; a later write sweeps the staging directories of dead processes.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from morphformer.errors import ConfigError

STAGING_MARKER = ".partial-"  # staging dirs are `.<out name>.partial-<pid>` beside out


def vector_feature(names: list[str]) -> dict:
    """A float32 [len(names)] feature whose dims are named (joints, or environment-state fields)."""
    return {"dtype": "float32", "shape": (len(names),), "names": list(names)}


def image_feature(height: int, width: int) -> dict:
    return {"dtype": "image", "shape": (height, width, 3), "names": ["height", "width", "channels"]}


def create_dataset(root: Path, repo_id: str, fps: int, features: dict[str, dict], robot_type: str):
    """An empty LeRobotDataset at `root` (images stored as PNG frames, no videos)."""
    import datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    datasets.disable_progress_bars()  # one bar per saved episode otherwise
    return LeRobotDataset.create(
        repo_id=repo_id,
        fps=fps,
        features=features,
        root=root,
        robot_type=robot_type,
        use_videos=False,
        video_backend="pyav",  # only read back; avoids probing torchcodec at create time
    )


def add_episode(dataset, columns: Mapping[str, np.ndarray], task: str) -> None:
    """One episode: `columns` feature -> [T, ...] values (T frames each), then saved."""
    frames = len(next(iter(columns.values())))
    for t in range(frames):
        dataset.add_frame({**{key: values[t] for key, values in columns.items()}, "task": task})
    dataset.save_episode()


def check_output(out: Path, overwrite: bool) -> None:
    """Refuse outputs we must not touch; the real write test is making the staging dir."""
    if not out.exists():
        return
    if not out.is_dir():
        raise ConfigError(f"--out {out} is an existing file; choose a directory path")
    if not any(out.iterdir()):
        return
    if not overwrite:
        raise ConfigError(f"--out {out} exists and is not empty; pass --overwrite to replace it or choose another path")
    if not (out / "meta" / "info.json").is_file():
        raise ConfigError(
            f"--out {out} is not a LeRobot dataset (no meta/info.json); --overwrite only replaces datasets, "
            "remove the directory yourself or choose another path"
        )


@contextlib.contextmanager
def staged_dataset(out: Path, overwrite: bool = False) -> Iterator[Path]:
    """`with staged_dataset(out) as root:` write and finalise a dataset at `root`; it becomes `out`
    when the block ends without an error, and nothing is left behind when it raises."""
    check_output(out, overwrite)
    staging = _make_staging_dir(out)
    try:
        yield staging / "dataset"
        _publish(staging / "dataset", out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _make_staging_dir(out: Path) -> Path:
    """A fresh hidden sibling of `out`; also removes staging dirs left by killed writers."""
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
        raise ConfigError(
            f"--out {out}: cannot write there ({err.strerror}: {err.filename}); choose a writable location"
        ) from err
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
    """Move the finished dataset onto `out` (checked by check_output); the old one goes last."""
    previous = dataset_root.parent / "previous"
    if out.is_dir():
        out.rename(previous)  # empty, or a dataset that --overwrite allowed
    dataset_root.rename(out)
