"""Fixtures of the bad-input tests (helpers: robust_helpers.py)."""

import json
import shutil
from pathlib import Path

import pytest
from robust_helpers import TASK

from morphformer.embodiment import BUILTIN_EMBODIMENTS, load_embodiment
from morphformer.testing.random_dataset import write_random_dataset


@pytest.fixture
def workdir(tmp_path, monkeypatch) -> Path:
    """A clean current directory, so a command that wrote a default output folder would show up."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture(scope="session")
def run(tmp_path_factory):
    """(tests of checkpoints) A 2-step tiny run on a panda whose description is a copied URDF (deleted by one test's copy)."""
    root = tmp_path_factory.mktemp("ckpt_run")
    robot = root / "robots" / "my_panda.urdf"
    robot.parent.mkdir()
    shutil.copy(BUILTIN_EMBODIMENTS["panda"], robot)
    data = write_random_dataset(
        root / "data", load_embodiment("panda").joint_names, episodes=1, frames=8, tasks=(TASK,)
    )
    config = root / "c.yaml"
    config.write_text(
        json.dumps(
            {
                "preset": "sim_tiny",
                "steps": 2,
                "save_interval": 1,
                "warmup_steps": 0,
                "num_workers": 0,
                "batch_size": 2,
                "keep_checkpoints": 0,
                "ema_decay": 0.9,
                "datasets": [{"repo_id": "local/p", "embodiment": str(robot), "root": str(data)}],
            }
        )
    )
    import morphformer.cli

    assert morphformer.cli.main(["train", "--config", str(config), "--output", str(root / "run"), "--no-progress"]) == 0
    return root
