"""Small random LeRobot datasets (panda 8 joints, so101 6 joints) for tiny training runs."""

import pytest
from train_helpers import TASK

from morphformer.embodiment import load_embodiment
from morphformer.testing.random_dataset import write_random_dataset


@pytest.fixture(scope="session")
def datasets(tmp_path_factory):
    root = tmp_path_factory.mktemp("train_data")
    return {
        name: write_random_dataset(
            root / name, load_embodiment(name).joint_names, episodes=2, frames=12, tasks=(TASK,), seed=i
        )
        for i, name in enumerate(("panda", "so101"))
    }
