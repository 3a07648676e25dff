"""Random LeRobot datasets for tests and benchmarks, written with LeRobot's own writer."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_random_dataset(
    root: Path,
    joint_names: list[str],
    episodes: int = 3,
    frames: int = 12,
    image_size: int = 16,
    cameras: tuple[str, ...] = ("scene", "wrist"),
    tasks: tuple[str, ...] = ("pick up the red cube",),
    fps: int = 10,
    action_dims: int | None = None,
    seed: int = 0,
    robot_type: str | None = None,
    nan_action_at: tuple[int, int] | None = None,
    action_splits: dict[str, int] | None = None,
    env_state_dims: int = 0,
) -> Path:
    """`episodes` x `frames` of smooth random state/actions ([J], named by joint) and noise images.

    `action_dims` other than len(joint_names) writes a dataset that does not match its embodiment.
    Episode e uses task `tasks[e % len(tasks)]`. `nan_action_at=(episode, frame)` writes a NaN action there.
    `action_splits` {key: dims} also writes the action's consecutive dims as those features (DROID's
    `action.joint_velocity` [7] + `action.gripper_position` [1]). `env_state_dims` > 0 adds a random
    `observation.environment_state` of that width (the state track's object and target poses).
    """
    import datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    datasets.disable_progress_bars()
    num_joints = len(joint_names)
    action_dims = num_joints if action_dims is None else action_dims
    action_names = list(joint_names) if action_dims == num_joints else [f"dim_{i}" for i in range(action_dims)]
    features = {
        "observation.state": {"dtype": "float32", "shape": (num_joints,), "names": list(joint_names)},
        "action": {"dtype": "float32", "shape": (action_dims,), "names": action_names},
        **{key: {"dtype": "float32", "shape": (dims,), "names": None} for key, dims in (action_splits or {}).items()},
        **(
            {"observation.environment_state": {"dtype": "float32", "shape": (env_state_dims,), "names": None}}
            if env_state_dims
            else {}
        ),
        **{
            f"observation.images.{cam}": {
                "dtype": "image",
                "shape": (image_size, image_size, 3),
                "names": ["height", "width", "channels"],
            }
            for cam in cameras
        },
    }
    root = Path(root)
    dataset = LeRobotDataset.create(
        repo_id=f"local/{root.name}",
        fps=fps,
        features=features,
        root=root,
        robot_type=robot_type,
        use_videos=False,
        video_backend="pyav",
    )
    rng = np.random.default_rng(seed)
    for episode in range(episodes):
        walk = np.cumsum(rng.normal(scale=0.1, size=(frames + 1, max(num_joints, action_dims))), axis=0)
        for t in range(frames):
            frame = {
                "observation.state": walk[t, :num_joints].astype(np.float32),
                "action": walk[t + 1, :action_dims].astype(np.float32),
                "task": tasks[episode % len(tasks)],
            }
            if (episode, t) == nan_action_at:
                frame["action"][0] = np.nan
            bounds = np.cumsum([0, *(action_splits or {}).values()])
            for key, lo, hi in zip(action_splits or {}, bounds[:-1], bounds[1:], strict=True):
                frame[key] = frame["action"][lo:hi]
            if env_state_dims:
                frame["observation.environment_state"] = rng.normal(size=env_state_dims).astype(np.float32)
            for cam in cameras:
                frame[f"observation.images.{cam}"] = rng.integers(0, 256, (image_size, image_size, 3), dtype=np.uint8)
            dataset.add_frame(frame)
        dataset.save_episode()
    dataset.finalize()
    return root
