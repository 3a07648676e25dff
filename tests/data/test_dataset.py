import dataclasses

import numpy as np
import pytest

from morphformer.data.dataset import DatasetSpec, EmbodimentDataset
from morphformer.errors import ConfigError, DatasetMismatchError
from morphformer.testing.random_dataset import write_random_dataset


def test_samples_carry_an_action_chunk_of_horizon_h(so101_dataset, so101):
    dataset = EmbodimentDataset(DatasetSpec("local/so101", "so101", root=str(so101_dataset)), so101, horizon=4)
    sample = dataset[3]
    assert sample["state"].shape == (6,) and sample["actions"].shape == (4, 6)
    assert set(sample["images"]) == {"scene", "wrist"} and sample["task"] == "pick up the red cube"
    actions = dataset.statistics_arrays()["action"]
    np.testing.assert_allclose(sample["actions"][0], actions[3])  # the chunk starts at the frame
    np.testing.assert_allclose(sample["actions"][1], actions[4])


def test_chunks_equal_lerobots_delta_timestamps(so101_dataset, so101):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    horizon = 6
    dataset = EmbodimentDataset(DatasetSpec("local/so101", "so101", root=str(so101_dataset)), so101, horizon=horizon)
    fps = dataset.lerobot.fps
    reference = LeRobotDataset(
        "local/so101",
        root=so101_dataset,
        delta_timestamps={"action": [i / fps for i in range(horizon)]},
        video_backend="pyav",
    )
    for index in range(len(dataset)):  # every frame, across the episode boundary and the dataset's end
        np.testing.assert_array_equal(dataset[index]["actions"], reference[index]["action"].numpy())


def test_delta_actions_are_relative_to_the_chunks_first_state_except_the_gripper(so101_dataset, so101):
    spec = DatasetSpec("local/so101", "so101", root=str(so101_dataset))
    absolute = EmbodimentDataset(spec, so101, horizon=4)
    delta = EmbodimentDataset(dataclasses.replace(spec, action_space="delta"), so101, horizon=4)
    sample, reference = delta[3], absolute[3]
    relative = np.array([name != "gripper" for name in so101.joint_names])
    np.testing.assert_allclose(sample["actions"], reference["actions"] - reference["state"] * relative, rtol=1e-6)
    np.testing.assert_allclose(
        delta.action_space.to_robot(sample["actions"], sample["state"]), reference["actions"], rtol=1e-6
    )
    stats = delta.statistics_arrays()["action"]  # every chunk entry, as the model predicts it
    assert stats.shape == (len(delta) * 4, 6)
    np.testing.assert_allclose(stats[3 * 4 : 4 * 4], sample["actions"], rtol=1e-6)


def test_unknown_action_space_is_a_config_error(so101_dataset, so101):
    with pytest.raises(ConfigError, match="choose from absolute, velocity, delta"):
        EmbodimentDataset(
            DatasetSpec("local/so101", "so101", root=str(so101_dataset), action_space="joint"), so101, horizon=4
        )


def test_chunk_past_episode_end_repeats_the_last_action(so101_dataset, so101):
    dataset = EmbodimentDataset(DatasetSpec("local/so101", "so101", root=str(so101_dataset)), so101, horizon=4)
    last = dataset[9]["actions"]  # frame 9 is the last of episode 0 (10 frames)
    np.testing.assert_allclose(last[1:], np.repeat(last[:1], 3, axis=0))


def test_action_dim_other_than_the_embodiment_is_a_mismatch(tmp_path, so101):
    root = write_random_dataset(tmp_path / "bad", so101.joint_names, episodes=1, frames=4, action_dims=7)
    with pytest.raises(DatasetMismatchError, match=r"'action' has 7 dims but embodiment 'so101' has 6 action joints"):
        EmbodimentDataset(DatasetSpec("local/bad", "so101", root=str(root)), so101, horizon=4)


def test_dataset_of_another_robot_is_a_mismatch(panda_dataset, so101):
    with pytest.raises(DatasetMismatchError, match="so101"):
        EmbodimentDataset(DatasetSpec("local/panda", "so101", root=str(panda_dataset)), so101, horizon=4)


def test_joint_names_in_another_order_are_a_mismatch(tmp_path, so101):
    root = write_random_dataset(tmp_path / "swapped", list(reversed(so101.joint_names)), episodes=1, frames=4)
    spec = DatasetSpec("local/swapped", "so101", root=str(root))
    with pytest.raises(DatasetMismatchError, match="check_joint_names"):
        EmbodimentDataset(spec, so101, horizon=2)
    assert len(EmbodimentDataset(dataclasses.replace(spec, check_joint_names=False), so101, horizon=2)) == 4


def test_missing_dataset_is_a_clear_error(tmp_path, so101):
    with pytest.raises(ConfigError, match=r"no LeRobot dataset at .*nowhere"):
        EmbodimentDataset(DatasetSpec("local/nowhere", "so101", root=str(tmp_path / "nowhere")), so101, horizon=4)
