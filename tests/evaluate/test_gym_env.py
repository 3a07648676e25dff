"""`morphformer eval --env MODULE:ENV_ID --adapter FILE`: a gymnasium env with its own observation
keys and action convention (the two-joint reacher of `morphformer.testing.reacher`: joint
increments, success in `info["reached"]`), evaluated in the built-in tasks' loop; `report` tables
it beside a built-in task's eval of the same checkpoint."""

import json
from typing import ClassVar

import numpy as np
import pytest

from morphformer.cli import main
from morphformer.errors import ConfigError
from morphformer.evaluate import EnvAdapter, RolloutConfig, evaluate_env
from morphformer.evaluate.gym_env import AdaptedEnv, make_gym_env
from morphformer.testing import reacher

ENV = f"morphformer.testing.reacher:{reacher.ENV_ID}"
TASK = "morphformer_testing_Reacher2-v0"  # the env id as a file name
ADAPTER = {
    "state": "joints",
    "environment_state": "goal",
    "images": {"camera": "camera"},
    "prompt": reacher.TASK,
    "action": "delta",
    "success": "info:reached",
}


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """One tiny checkpoint of two robots: the reacher (its imported recordings, camera -> scene)
    and the Panda (random data), so that it runs in the reacher env and in a built-in task."""
    from morphformer.data.dataset import DatasetSpec
    from morphformer.data.importer import ImportConfig, import_recordings
    from morphformer.embodiment import load_embodiment
    from morphformer.model.configuration import get_config
    from morphformer.testing.checkpoints import smoke_config
    from morphformer.testing.random_dataset import write_random_dataset
    from morphformer.train.trainer import train

    root = tmp_path_factory.mktemp("gym")
    example = reacher.write_example(root / "example", episodes=2)
    import_recordings(ImportConfig(example / "recordings", str(example / "reacher.urdf"), root / "data" / "reacher"))
    panda = write_random_dataset(
        root / "data" / "panda", load_embodiment("panda").joint_names, episodes=1, frames=8, image_size=32
    )
    datasets = (
        DatasetSpec(
            "local/reacher",
            str(example / "reacher.urdf"),
            root=str(root / "data" / "reacher"),
            cameras={"camera": "scene"},
        ),
        DatasetSpec("local/panda", "panda", root=str(panda)),
    )
    return train(smoke_config(root / "run", datasets, 1, model=get_config("tiny")), show_progress=False)


def _adapter_file(path, **changes):
    path.write_text(json.dumps({**ADAPTER, **changes}))
    return path


def test_eval_in_a_gymnasium_env_writes_the_builtin_files_and_report_tables_both(checkpoint, tmp_path, capsys):
    run = checkpoint.parent.parent
    env_out, task_out = tmp_path / "env_eval", tmp_path / "task_eval"
    common = ["--checkpoint", str(run), "--json"]
    argv = [
        "eval",
        *common,
        "--trials",
        "3",
        "--num-envs",
        "2",
        "--embodiment",
        "reacher2",
        "--env",
        ENV,
        "--adapter",
        str(_adapter_file(tmp_path / "a.json")),
        "--out",
        str(env_out),
    ]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    (task,) = summary["tasks"]
    assert (task["embodiment"], task["task"], task["trials"]) == ("reacher2", TASK, 3)
    assert task["ci_low"] <= task["sr"] <= task["ci_high"]
    rows = (env_out / f"trials_reacher2_{TASK}.csv").read_text().splitlines()
    assert len(rows) == 4 and [r.split(",")[0] for r in rows[1:]] == ["0", "1", "2"]
    steps = [int(r.split(",")[3]) for r in rows[1:]]
    assert all(1 <= s <= reacher.EPISODE_STEPS for s in steps)  # the env's own time limit ends a trial
    assert json.loads((env_out / "summary.json").read_text())["tasks"] == summary["tasks"]

    task_argv = [
        "eval",
        *common,
        "--task",
        "cube_in_bowl",
        "--embodiment",
        "panda",
        "--trials",
        "1",
        "--max-steps",
        "2",
    ]
    assert main([*task_argv, "--out", str(task_out)]) == 0
    capsys.readouterr()
    assert (
        main(
            [
                "report",
                str(env_out),
                str(task_out),
                "--label",
                "reacher",
                "--label",
                "panda",
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 0
    )
    table = (tmp_path / "r" / "table.md").read_text().splitlines()
    assert f"reacher2/{TASK}" in table[0] and "panda/cube_in_bowl" in table[0]
    assert table[2].startswith("| reacher |") and table[3].startswith("| panda |")


def test_same_seeds_give_the_same_trials_through_the_python_entry_point(checkpoint, tmp_path):
    config = RolloutConfig(trials=2, num_envs=2, max_steps=5)
    adapter = EnvAdapter.from_dict(ADAPTER)
    first, second = (evaluate_env(checkpoint, ENV, adapter, config, embodiment="reacher2") for _ in range(2))
    assert first.trials == second.trials and (first.embodiment, first.task) == ("reacher2", TASK)
    assert all(t.steps <= 5 for t in first.trials)


class _Targets:
    """A stand-in policy: every chunk holds the goal's joint angles (absolute targets)."""

    embodiments: ClassVar = {"reacher2": type("E", (), {"joint_names": list(reacher.JOINTS)})()}
    default_embodiment = "reacher2"

    def infer_batch(self, observations):
        goals = [reacher.goal_joints(obs["environment_state"]) for obs in observations]
        return np.stack([np.repeat(g[None], 8, axis=0) for g in goals])

    def command_mode(self, embodiment):
        return "absolute"


def test_absolute_targets_become_the_envs_increments_and_reach_every_goal():
    result = evaluate_env(_Targets(), ENV, EnvAdapter.from_dict(ADAPTER), RolloutConfig(trials=5, num_envs=2))
    assert result.rate.successes == 5  # the adapter turned targets into increments that reach
    assert all(t.time_to_success == pytest.approx(t.steps / 10) for t in result.trials)  # the env's render_fps


@pytest.mark.parametrize(
    ("env_action", "command_mode", "expected"),
    [
        ("absolute", "absolute", [1.0, 2.0]),
        ("delta", "absolute", [0.5, 1.0]),
        ("velocity", "absolute", [5.0, 10.0]),
        ("velocity", "velocity", [1.0, 2.0]),
        ("delta", "velocity", [0.1, 0.2]),
        ("absolute", "velocity", [0.6, 1.2]),
    ],
)
def test_a_command_becomes_the_envs_action(env_action, command_mode, expected):
    adapter = EnvAdapter.from_dict({**ADAPTER, "action": env_action, "control_hz": 10})
    action = adapter.env_action(np.array([1.0, 2.0]), np.array([0.5, 1.0]), command_mode, reacher.JOINTS)
    np.testing.assert_allclose(action, expected, rtol=1e-6)


def test_the_gripper_maps_linearly_and_is_not_converted():
    gripper = {"joint": "elbow", "policy_range": [0.0, 0.04], "env_range": [-1.0, 1.0]}
    adapter = EnvAdapter.from_dict({**ADAPTER, "gripper": gripper})
    action = adapter.env_action(np.array([1.0, 0.03]), np.array([0.5, 0.0]), "absolute", reacher.JOINTS)
    np.testing.assert_allclose(action, [0.5, 0.5])
    with pytest.raises(ConfigError, match=r"gripper\.joint 'finger'"):
        EnvAdapter.from_dict({**ADAPTER, "gripper": {**gripper, "joint": "finger"}}).check_binding(
            "absolute", reacher.JOINTS
        )


def test_observations_map_by_key_and_a_missing_key_names_what_is_there():
    adapter = EnvAdapter.from_dict({**ADAPTER, "state": ["joints", "goal"], "prompt": "", "prompt_key": "text"})
    obs = {"joints": np.ones(2), "goal": np.zeros(2), "camera": np.zeros((4, 4, 3), np.uint8), "text": "go"}
    mapped = adapter.policy_observation(obs)
    assert mapped["state"].tolist() == [1, 1, 0, 0] and mapped["task"] == "go"
    assert mapped["images"]["camera"].shape == (4, 4, 3) and mapped["environment_state"].tolist() == [0, 0]
    with pytest.raises(ConfigError, match=r"has no 'qpos' .*it has joints, goal"):
        EnvAdapter.from_dict({**ADAPTER, "state": "robot/qpos"}).policy_observation({"robot": {"joints": 1, "goal": 2}})


def test_an_env_whose_action_is_not_the_policys_joints_is_refused():
    with pytest.raises(ConfigError, match=r"action space has shape \(2,\) but the policy drives 3 joints"):
        AdaptedEnv(make_gym_env(ENV), EnvAdapter.from_dict(ADAPTER), "absolute", ("a", "b", "c"))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"action": "torque"}, "action: Cannot convert 'torque'"),
        ({"success": "reached"}, "success 'reached'"),
        ({"prompt": ""}, "give one of prompt"),
        ({"colour": "red"}, "colour"),
        ({"control_hz": -1}, "control_hz"),
    ],
)
def test_a_bad_adapter_is_one_line_and_exit_2(change, message, checkpoint, tmp_path, capsys):
    adapter = _adapter_file(tmp_path / "bad.json", **change)
    argv = [
        "eval",
        "--checkpoint",
        str(checkpoint),
        "--env",
        ENV,
        "--adapter",
        str(adapter),
        "--out",
        str(tmp_path / "o"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and message in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--env", "no_such_module:X-v0", "--adapter", "a.json"], "cannot import 'no_such_module'"),
        (["--env", "NoSuchEnv-v0", "--adapter", "a.json"], "no gymnasium env 'NoSuchEnv-v0'"),
        (["--env", ENV], "needs --adapter"),
        (["--env", ENV, "--task", "cube_in_bowl", "--adapter", "a.json"], "not both"),
        (["--env", ENV, "--adapter", "a.json", "--env-kwargs", "[1]"], "JSON object"),
    ],
)
def test_bad_env_flags_are_one_line(flags, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _adapter_file(tmp_path / "a.json")
    assert main(["eval", "--checkpoint", str(tmp_path), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err
