"""`morphformer train` on robots and datasets that used to fail deep inside a run."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from robust_helpers import assert_bad_input, run_cli, snapshot

from morphformer.embodiment import EmbodimentBatch, load_embodiment
from morphformer.errors import ConfigError
from morphformer.policy import load_policy
from morphformer.testing.random_dataset import write_random_dataset

TASK = "put the cube in the bowl"


def chain_urdf(path: Path, joints: int) -> Path:
    links = "".join(f'<link name="l{i}"/>' for i in range(joints + 1))
    body = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/><origin xyz="0 0 0.05"/>'
        f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(joints)
    )
    path.write_text(f'<robot name="chain{joints}">{links}{body}</robot>')
    return path


def config_file(path: Path, datasets: list[dict], **fields) -> Path:
    path.write_text(
        json.dumps({"preset": "sim_tiny", "num_workers": 0, "warmup_steps": 0, "datasets": datasets, **fields})
    )
    return path


def train(capsys, config: Path, out: Path, *extra):
    return run_cli(capsys, "train", "--config", config, "--output", out, "--no-progress", *extra)


def test_robot_with_more_joints_than_action_dims_is_refused_at_binding(capsys, workdir):
    robot = chain_urdf(workdir / "chain33.urdf", 33)
    config = config_file(
        workdir / "c.json", [{"repo_id": "local/x", "embodiment": str(robot), "root": str(workdir / "no_data")}]
    )
    before = snapshot(workdir)
    assert_bad_input(
        train(capsys, config, workdir / "run"),
        "embodiment 'chain33' has 33 action joints, more than the 32 action dims of model 'tiny'",
        "use a model with more action dims (--model.max_action_dim=33)",
    )
    assert snapshot(workdir) == before  # no run folder
    assert run_cli(capsys, "embodiment", "show", robot, "--json")[0] == 0  # the robot itself is fine


def test_embodiment_batch_refuses_a_robot_wider_than_max_joints(tmp_path):
    robot = load_embodiment(chain_urdf(tmp_path / "chain33.urdf", 33))
    with pytest.raises(ConfigError, match="33 action joints, more than the 32 action dims"):
        EmbodimentBatch.from_embodiments([robot], max_joints=32)


def test_one_joint_robot_trains_and_infers(capsys, workdir):
    """LeRobot returns a 0-d value per frame for a feature of shape (1,): the dataset reshapes it to [1]."""
    robot = chain_urdf(workdir / "one.urdf", 1)
    data = write_random_dataset(workdir / "one_data", ["j0"], episodes=1, frames=6, tasks=(TASK,))
    assert json.loads((data / "meta" / "info.json").read_text())["features"]["observation.state"]["shape"] == [1]
    config = config_file(
        workdir / "c.json",
        [{"repo_id": "local/one", "embodiment": str(robot), "root": str(data)}],
        steps=1,
        batch_size=2,
        save_interval=1,
    )
    code, _, err = train(capsys, config, workdir / "run")
    assert code == 0, err
    policy = load_policy(workdir / "run")
    obs = {
        "state": np.zeros(1, np.float32),
        "task": TASK,
        "images": {c: np.zeros((16, 16, 3), np.uint8) for c in ("scene", "wrist")},
    }
    actions = policy.infer(obs)
    assert actions.shape == (16, 1) and np.isfinite(actions).all()


@pytest.mark.parametrize(("column", "value"), [("observation.state", np.nan), ("action", np.inf)])
def test_a_non_finite_column_is_refused_when_the_dataset_opens(column, value, capsys, workdir):
    joints = load_embodiment("so101").joint_names
    data = write_random_dataset(workdir / "bad_values", joints, episodes=1, frames=6, tasks=(TASK,))
    _poke_parquet(data, column, frame=3, value=value)
    config = config_file(
        workdir / "c.json", [{"repo_id": "local/s", "embodiment": "so101", "root": str(data)}], steps=1, batch_size=2
    )
    before = snapshot(workdir)
    assert_bad_input(
        train(capsys, config, workdir / "run"),
        f"dataset {data}: non-finite {column!r} values in 1 frame(s), the first is frame 3",
        "fix or drop those frames",
    )
    assert snapshot(workdir) == before  # before the run folder: not at the first batch


def test_a_dataset_without_episodes_says_so(capsys, workdir):
    """(was: "cannot reach the hub": LeRobot looked for the missing data files online)"""
    data = write_random_dataset(workdir / "empty", load_embodiment("so101").joint_names, episodes=0, tasks=(TASK,))
    config = config_file(workdir / "c.json", [{"repo_id": "local/e", "embodiment": "so101", "root": str(data)}])
    before = snapshot(workdir)
    assert_bad_input(
        train(capsys, config, workdir / "run"),
        f"dataset {data}: holds no episode (meta/info.json: total_episodes 0); record at least one episode",
    )
    assert snapshot(workdir) == before


def test_a_prompt_longer_than_max_token_len_is_refused_before_the_run_folder(capsys, workdir):
    long_task = " ".join(f"word{i}" for i in range(80))
    data = write_random_dataset(
        workdir / "long", load_embodiment("so101").joint_names, episodes=2, frames=4, tasks=(TASK, long_task)
    )
    config = config_file(
        workdir / "c.json", [{"repo_id": "local/l", "embodiment": "so101", "root": str(data)}], steps=1, batch_size=2
    )
    before = snapshot(workdir)
    assert_bad_input(
        train(capsys, config, workdir / "run"),
        "the prompt of task 'word0 word1",  # `check` (train/check.py) finds it first, from the datasets' meta/
        "more than max_token_len=64",
        "set --model.max_token_len=",
    )
    assert snapshot(workdir) == before  # no runs/<name>/config.yaml nor tensorboard/


@pytest.mark.parametrize("damage", ["truncated", "garbled"])
def test_broken_parquet_file_is_one_line(damage, capsys, workdir):
    joints = load_embodiment("so101").joint_names
    data = write_random_dataset(workdir / "broken", joints, episodes=1, frames=4, tasks=(TASK,))
    (parquet,) = sorted((data / "data").rglob("*.parquet"))
    raw = parquet.read_bytes()
    parquet.write_bytes(
        raw[: len(raw) // 2] if damage == "truncated" else raw[:4] + bytes(b ^ 0x5A for b in raw[4:-8]) + raw[-8:]
    )
    config = config_file(
        workdir / "c.json", [{"repo_id": "local/b", "embodiment": "so101", "root": str(data)}], steps=1, batch_size=2
    )
    for cache in data.rglob("cache*"):  # nothing cached from writing may stand in for the damaged file
        shutil.rmtree(cache) if cache.is_dir() else cache.unlink()
    before = snapshot(workdir)
    line = assert_bad_input(
        train(capsys, config, workdir / "run"),
        f"dataset {data}: cannot read its data files",
        "truncated or corrupt: record or download the dataset again",
    )
    assert "DatasetGenerationError" not in line or line.count("\n") == 0
    assert not (workdir / "run").exists() and {k for k in snapshot(workdir) if not k.startswith("broken")} == {
        k for k in before if not k.startswith("broken")
    }


def _poke_parquet(root: Path, column: str, frame: int, value: float) -> None:
    """Set one value of a list column in the dataset's (single) data file, in place."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    (path,) = sorted((root / "data").rglob("*.parquet"))
    table = pq.read_table(path)
    rows = table.column(column).to_pylist()
    rows[frame][0] = value
    index = table.schema.get_field_index(column)
    table = table.set_column(index, table.schema.field(index), pa.array(rows, type=table.schema.field(index).type))
    pq.write_table(table, path)


@pytest.mark.parametrize("target", ["meta/info.json", "meta/episodes"])
def test_broken_meta_file_is_one_line(target, capsys, workdir):
    joints = load_embodiment("so101").joint_names
    data = write_random_dataset(workdir / "broken", joints, episodes=1, frames=4, tasks=(TASK,))
    path = data / target if target.endswith(".json") else sorted((data / target).rglob("*.parquet"))[0]
    path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])
    config = config_file(
        workdir / "c.json", [{"repo_id": "local/b", "embodiment": "so101", "root": str(data)}], steps=1, batch_size=2
    )
    assert_bad_input(
        train(capsys, config, workdir / "run"),
        f"dataset {data}: cannot read its meta/ files",
        "truncated or corrupt: record or download the dataset again",
    )
    assert not (workdir / "run").exists()
