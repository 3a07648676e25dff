"""The paper's dataset presets: local datasets written with exactly each published schema
(LeRobot's writer; images scaled down to 16x16 and stored as images, not video) train through
the presets, and DROID's 1/8 subset is a fixed seeded draw of episodes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from morphformer.data.dataset import EmbodimentDataset, select_episodes
from morphformer.data.presets import (
    DATASET_PRESETS,
    DROID_SUBSET_FRACTION,
    PI05_SLOTS,
    droid_so101_mixture,
    paper_dataset,
)
from morphformer.embodiment import load_embodiment
from morphformer.errors import ConfigError
from morphformer.testing.random_dataset import write_random_dataset

TASK = "put the marker in the cup"


def write_preset_dataset(root, name: str, episodes: int = 2, frames: int = 10):
    preset = DATASET_PRESETS[name]
    return write_random_dataset(
        root / name,
        list(preset.state_names),
        episodes=episodes,
        frames=frames,
        image_size=16,
        cameras=tuple(preset.cameras),
        tasks=(TASK,),
        fps=preset.fps,
        robot_type=preset.robot_type,
        action_splits=preset.action_splits,
    )


@pytest.mark.parametrize("name", DATASET_PRESETS)
def test_preset_schema_matches_its_embodiment(name, tmp_path):
    preset = DATASET_PRESETS[name]
    assert len(preset.state_names) == len(preset.action_names) == load_embodiment(preset.embodiment).num_joints
    assert set(preset.cameras.values()) <= set(PI05_SLOTS)
    root = write_preset_dataset(tmp_path, name)
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["fps"] == preset.fps
    assert info["features"]["observation.state"]["names"] == list(preset.state_names)
    assert {f"observation.images.{c}" for c in preset.cameras} <= set(info["features"])
    dataset = EmbodimentDataset(preset.spec(root=str(root)), load_embodiment(preset.embodiment), horizon=4)
    sample = dataset[3]
    assert sample["actions"].shape == (4, len(preset.action_names)) and sample["task"] == TASK
    assert set(sample["images"]) == set(preset.cameras)


def test_droid_trains_on_joint_velocities_and_the_gripper_position_as_openpi_pi05_droid(tmp_path):
    root = write_preset_dataset(tmp_path, "droid", episodes=1, frames=6)
    dataset = EmbodimentDataset(
        paper_dataset("droid", root=str(root), episode_fraction=1.0), load_embodiment("panda"), horizon=2
    )
    assert dataset.action_space.kind == "velocity"
    info = json.loads((root / "meta" / "info.json").read_text())["features"]
    assert info["action.joint_velocity"]["shape"] == [7] and info["action.gripper_position"]["shape"] == [1]
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    row = LeRobotDataset("local/droid", root=root, video_backend="pyav")[2]
    expected = np.concatenate([row["action.joint_velocity"].numpy(), row["action.gripper_position"].numpy().reshape(1)])
    np.testing.assert_array_equal(dataset[2]["actions"][0], expected)


def test_droid_subset_is_a_fixed_eighth_of_the_episodes(tmp_path):
    root = write_preset_dataset(tmp_path, "droid", episodes=16, frames=3)
    spec = paper_dataset("droid", root=str(root))
    assert spec.episode_fraction == DROID_SUBSET_FRACTION
    first = EmbodimentDataset(spec, load_embodiment("panda"), horizon=2)
    again = EmbodimentDataset(spec, load_embodiment("panda"), horizon=2)
    assert len(first.episodes) == 2 and first.episodes == again.episodes == select_episodes(16, 0.125, 0)
    assert len(first) == 2 * 3
    kept = {int(first.lerobot[i]["episode_index"]) for i in range(len(first))}
    assert kept == set(first.episodes)
    assert select_episodes(16, 0.125, 1) != first.episodes or select_episodes(16, 0.125, 2) != first.episodes
    with pytest.raises(ConfigError, match="episode_fraction"):
        select_episodes(16, 0.0, 0)


def _train(datasets, tmp_path):
    from morphformer.policy import load_policy
    from morphformer.testing.checkpoints import smoke_config
    from morphformer.train.trainer import train

    config = smoke_config(tmp_path / "run", datasets, steps=2, image_slots=PI05_SLOTS)
    return load_policy(train(config, show_progress=False))


def _obs(name: str) -> dict:
    preset = DATASET_PRESETS[name]
    images = {cam: np.zeros((16, 16, 3), np.uint8) for cam in preset.cameras}
    return {"state": np.zeros(len(preset.state_names), np.float32), "images": images, "task": TASK}


def test_g1_dex1_preset_trains_and_infers(tmp_path):
    root = write_preset_dataset(tmp_path, "g1_dex1")
    policy = _train((paper_dataset("g1_dex1", root=str(root)),), tmp_path)
    assert policy.infer(_obs("g1_dex1")).shape == (16, 16)


def test_droid_so101_mixture_trains_both_embodiments_8_to_2(tmp_path):
    droid, so101 = droid_so101_mixture(
        str(write_preset_dataset(tmp_path, "droid", episodes=8)), str(write_preset_dataset(tmp_path, "so101_orange"))
    )
    assert (droid.weight, so101.weight, droid.episode_fraction) == (8.0, 2.0, 0.125)
    policy = _train((droid, so101), tmp_path)
    assert policy.infer(_obs("droid"), embodiment="panda").shape == (16, 8)
    assert policy.infer(_obs("so101_orange"), embodiment="so101").shape == (16, 6)
