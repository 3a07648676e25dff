"""`morphformer import`: .npz recordings -> a LeRobot dataset bound to one's own URDF, written
atomically; recordings that do not fit the robot are one line, and nothing is written."""

import numpy as np
import pytest

from morphformer.cli import main
from morphformer.data.dataset import DatasetSpec, EmbodimentDataset
from morphformer.data.writer import STAGING_MARKER
from morphformer.embodiment import load_embodiment
from morphformer.testing import reacher


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    return reacher.write_example(tmp_path_factory.mktemp("import") / "example", episodes=2)


def test_recordings_become_a_dataset_that_trains_on_the_urdf(example, tmp_path, capsys):
    out = tmp_path / "data"
    urdf = str(example / "reacher.urdf")
    assert main(["import", "--episodes", str(example / "recordings"), "--embodiment", urdf, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2 episodes" in printed and '"env_state_key": "observation.environment_state"' in printed
    spec = DatasetSpec("local/data", urdf, root=str(out), env_state_key="observation.environment_state")
    dataset = EmbodimentDataset(spec, load_embodiment(urdf), horizon=4)
    first = np.load(example / "recordings" / "episode_000.npz")
    sample = dataset[0]
    np.testing.assert_allclose(sample["state"], first["state"][0])
    np.testing.assert_allclose(sample["actions"][0], first["action"][0])
    np.testing.assert_allclose(sample["environment_state"], first["environment_state"][0])
    assert sample["task"] == reacher.TASK and dataset.cameras == ["camera"]
    assert len(dataset) == sum(len(np.load(f)["state"]) for f in (example / "recordings").glob("*.npz"))
    assert dataset.lerobot.meta.robot_type == "reacher2"


def _bad_episode(tmp_path, case):
    arrays = dict(np.load(reacher.write_example(tmp_path / "ex", 1) / "recordings" / "episode_000.npz"))
    if case == "state dims":
        arrays["state"] = np.zeros((len(arrays["state"]), 3), np.float32)
    elif case == "short action":
        arrays["action"] = arrays["action"][:-1]
    elif case == "unknown key":
        arrays["velocity"] = arrays["state"]
    elif case == "nan":
        arrays["action"][0, 0] = np.nan
    elif case == "image dtype":
        arrays["images.camera"] = arrays["images.camera"].astype(np.float32)
    elif case == "no task":
        del arrays["task"]
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("state dims", "state has 3 dims per frame but the embodiment has 2 action joints (shoulder, elbow)"),
        ("short action", "action has shape"),
        ("unknown key", "unknown keys velocity"),
        ("nan", "action has non-finite values"),
        ("image dtype", "images.camera is float32"),
        ("no task", "no task"),
    ],
)
def test_recordings_that_do_not_fit_are_one_line_and_nothing_is_written(case, message, tmp_path, capsys):
    path = _bad_episode(tmp_path, case)
    out = tmp_path / "data"
    argv = ["import", "--episodes", str(path), "--embodiment", str(tmp_path / "ex" / "reacher.urdf"), "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {path}: ") and "\n" not in err and message in err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if STAGING_MARKER in p.name]


def test_episodes_of_different_features_are_refused(example, tmp_path, capsys):
    folder = tmp_path / "recordings"
    folder.mkdir()
    arrays = dict(np.load(example / "recordings" / "episode_000.npz"))
    np.savez(folder / "a.npz", **arrays)
    np.savez(folder / "b.npz", **{k: v for k, v in arrays.items() if k != "environment_state"})
    argv = [
        "import",
        "--episodes",
        str(folder),
        "--embodiment",
        str(example / "reacher.urdf"),
        "--out",
        str(tmp_path / "d"),
    ]
    assert main(argv) == 2
    assert "b.npz: features" in capsys.readouterr().err and not (tmp_path / "d").exists()
