"""`morphformer collect`: the dataset it writes, its summary, its errors, and what an interrupt leaves."""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from morphformer.cli import main
from morphformer.data.writer import STAGING_MARKER
from morphformer.sim import collect, make_env
from morphformer.sim.derive import rig_for
from morphformer.sim.env import ENV_STATE_NAMES

EMBODIMENT, TASK = "panda", "cube_in_bowl"
IMAGE_SIZE = 32
CHUNK = 16


def _collect(out: Path, *extra: str, episodes: int = 2, embodiment: str = EMBODIMENT, task: str = TASK) -> list[str]:
    return [
        "collect",
        "--embodiment",
        embodiment,
        "--task",
        task,
        "--episodes",
        str(episodes),
        "--image-size",
        str(IMAGE_SIZE),
        "--out",
        str(out),
        *extra,
    ]


def _load(root: Path, **kwargs):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/test", root=root, video_backend="pyav", **kwargs)


@pytest.fixture(scope="module")
def collected(tmp_path_factory) -> tuple[Path, dict]:
    """A 2-episode dataset written by the CLI, and its --json summary."""
    out = tmp_path_factory.mktemp("collect") / "ds"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        status = main(_collect(out, "--json"))
    assert status == 0
    return out, json.loads(stdout.getvalue().strip().splitlines()[-1])


def test_dataset_loads_offline_with_a_16_step_action_chunk(collected):
    out, _ = collected
    fps = _load(out).fps
    dataset = _load(out, delta_timestamps={"action": [i / fps for i in range(CHUNK)]})
    assert dataset.num_episodes == 2
    assert dataset.meta.robot_type == EMBODIMENT
    joint_names = dataset.features["observation.state"]["names"]
    sample = dataset[0]
    assert dataset.features["observation.environment_state"]["names"] == list(ENV_STATE_NAMES)
    assert sample["observation.environment_state"].shape == (14,)
    assert sample["action"].shape == (CHUNK, len(joint_names))
    assert not sample["action_is_pad"].any()  # an expert episode is longer than one chunk
    assert sample["observation.state"].shape == (len(joint_names),)
    for camera in collect.CAMERAS:
        assert sample[f"observation.images.{camera}"].shape == (3, IMAGE_SIZE, IMAGE_SIZE)
    assert isinstance(sample["task"], str) and sample["task"]


def test_json_summary_is_the_last_line_and_counts_what_was_written(collected):
    out, summary = collected
    assert set(summary) == {"episodes", "attempts", "expert_success_rate", "frames", "seconds"}
    assert summary["episodes"] == 2
    assert summary["attempts"] >= 2
    assert summary["expert_success_rate"] == pytest.approx(2 / summary["attempts"])
    assert summary["frames"] == _load(out).num_frames
    assert summary["seconds"] > 0


def test_dataset_holds_the_expert_rollouts_of_the_recorded_seeds(collected):
    out, _ = collected
    sidecar = json.loads((out / collect.SIDECAR).read_text())
    assert sidecar["embodiment"] == EMBODIMENT and sidecar["task"] == TASK
    rig = rig_for(EMBODIMENT)
    assert (sidecar["action_mode"], sidecar["control_hz"], sidecar["fps"]) == ("absolute", 15.0, 15)
    assert (sidecar["obs_mode"], sidecar["image_size"], sidecar["action_noise"]) == (
        "rgb",
        IMAGE_SIZE,
        rig.action_noise,
    )
    dataset = _load(out)
    assert dataset.fps == 15
    from morphformer.sim import make_env

    env = make_env(EMBODIMENT, TASK, obs_mode="rgb", image_size=IMAGE_SIZE)
    replay = collect.rollout(env, sidecar["seeds"][0], sidecar["action_noise"])  # the same DART noise
    env.close()
    assert replay.success
    first = dataset.hf_dataset.filter(lambda row: row["episode_index"] == 0)
    np.testing.assert_array_equal(np.stack(first["action"]), replay.actions)
    np.testing.assert_array_equal(np.stack(first["observation.state"]), replay.states)
    np.testing.assert_array_equal(np.stack(first["observation.environment_state"]), replay.env_states)


def test_failed_episodes_are_dropped_and_new_seeds_tried(tmp_path, monkeypatch, capsys):
    real_rollout = collect.rollout

    def odd_seeds_fail(env, seed, *noise):
        episode = real_rollout(env, seed, *noise)
        return dataclasses.replace(episode, success=episode.success and seed % 2 == 0)

    monkeypatch.setattr(collect, "rollout", odd_seeds_fail)
    out = tmp_path / "ds"
    assert main(_collect(out, "--json")) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    seeds = json.loads((out / collect.SIDECAR).read_text())["seeds"]
    assert all(seed % 2 == 0 for seed in seeds) and len(seeds) == 2
    assert summary["attempts"] >= 3
    assert _load(out).num_episodes == 2


def test_falling_short_within_max_attempts_writes_what_succeeded_and_exits_1(tmp_path, monkeypatch, capsys):
    real_rollout = collect.rollout
    monkeypatch.setattr(
        collect,
        "rollout",
        lambda env, seed, *n: dataclasses.replace(real_rollout(env, seed, *n), success=seed == collect.DEMO_SEED),
    )
    out = tmp_path / "ds"
    assert main(_collect(out, "--max-attempts", "2", "--json")) == 1
    captured = capsys.readouterr()
    assert "only 1 of 2 episodes" in captured.err
    assert json.loads(captured.out.strip().splitlines()[-1])["episodes"] == 1
    assert _load(out).num_episodes == 1


def test_no_success_within_max_attempts_is_an_error_and_writes_nothing(tmp_path, monkeypatch, capsys):
    real_rollout = collect.rollout
    monkeypatch.setattr(
        collect, "rollout", lambda env, seed, *n: dataclasses.replace(real_rollout(env, seed, *n), success=False)
    )
    out = tmp_path / "ds"
    assert main(_collect(out, "--max-attempts", "2")) == 2
    assert "none of 2 attempts" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_workers_do_not_change_the_dataset(collected, tmp_path):
    out, _ = collected
    parallel = tmp_path / "ds"
    assert main(_collect(parallel, "--workers", "2")) == 0
    one, two = _load(out).hf_dataset, _load(parallel).hf_dataset
    np.testing.assert_array_equal(np.stack(one["action"]), np.stack(two["action"]))
    np.testing.assert_array_equal(np.stack(one["episode_index"]), np.stack(two["episode_index"]))


def test_collect_with_a_config_writes_what_the_command_writes(tmp_path):
    cli_out = tmp_path / "cli" / "ds"
    assert main(_collect(cli_out, "--obs-mode", "state", episodes=1, embodiment="so101", task="orange_on_plate")) == 0
    config = collect.CollectConfig(
        "so101", "orange_on_plate", 1, tmp_path / "api" / "ds", image_size=IMAGE_SIZE, obs_mode="state"
    )
    result = collect.collect(config)
    assert not result.short and result.out == config.out and result.summary()["episodes"] == 1
    cli, api = _load(cli_out).hf_dataset, _load(config.out).hf_dataset
    for key in ("observation.state", "observation.environment_state", "action", "episode_index"):
        np.testing.assert_array_equal(np.stack(cli[key]), np.stack(api[key]))
    assert (cli_out / collect.SIDECAR).read_text() == (config.out / collect.SIDECAR).read_text()


@pytest.mark.parametrize(
    "case",
    [
        "unknown embodiment",
        "unknown task",
        "a task of another robot",
        "unwritable output",
        "non-empty output",
        "overwrite a non-dataset",
        "negative action noise",
    ],
)
def test_bad_input_is_a_one_line_error_with_status_2(case, tmp_path, capsys):
    out = tmp_path / "ds"
    argv = _collect(out)
    if case == "unknown embodiment":
        argv[argv.index(EMBODIMENT)] = "no_such_robot"
    elif case == "unknown task":
        argv[argv.index(TASK)] = "no_such_task"
    elif case == "negative action noise":
        argv += ["--action-noise", "-0.1"]
    elif case == "a task of another robot":
        argv[argv.index(EMBODIMENT)] = "ur5e"  # the UR5e runs the Panda's scenes, not the SO-101's
        argv[argv.index(TASK)] = "orange_on_plate"
    elif case == "unwritable output":
        (tmp_path / "a_file").write_text("")
        out = tmp_path / "a_file" / "ds"
        argv[argv.index("--out") + 1] = str(out)
    else:
        out.mkdir()
        (out / "notes.txt").write_text("keep me")
        if case == "overwrite a non-dataset":
            argv.append("--overwrite")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    if case in ("unknown embodiment", "unknown task", "a task of another robot", "negative action noise"):
        assert not out.exists()
    if out.is_dir():
        assert (out / "notes.txt").read_text() == "keep me"
    assert not [p.name for p in tmp_path.iterdir() if STAGING_MARKER in p.name]


def test_overwrite_replaces_an_existing_dataset(collected, tmp_path):
    copy = tmp_path / "ds"
    assert main(_collect(copy, episodes=1)) == 0
    assert main(_collect(copy, "--overwrite")) == 0
    assert _load(copy).num_episodes == 2
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_ctrl_c_mid_collect_leaves_nothing_behind(tmp_path, monkeypatch):
    real_write = collect._write_episode
    written = []

    def interrupt_after_first_episode(dataset, episode):
        if written:
            raise KeyboardInterrupt  # what Ctrl-C raises, here between two saved episodes
        real_write(dataset, episode)
        written.append(episode.seed)

    monkeypatch.setattr(collect, "_write_episode", interrupt_after_first_episode)
    assert main(_collect(tmp_path / "ds")) == 130
    gc.collect()  # LeRobot flushes unfinalized datasets on garbage collection; nothing may reappear
    assert written and list(tmp_path.iterdir()) == []


def _collect_until_an_episode_is_staged(out: Path, *extra: str, timeout: float) -> subprocess.Popen:
    """`morphformer collect` of 1000 episodes into `out` in a subprocess, returned once an episode is
    on disk in its staging dir, i.e. mid-way through a dataset that would load."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    command = [sys.executable, "-m", "morphformer.cli", *_collect(out, *extra, episodes=1000)]
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    staging = out.parent / f".{out.name}{STAGING_MARKER}{process.pid}"
    deadline = time.monotonic() + timeout
    while not list(staging.glob("dataset/data/*/*.parquet")) and time.monotonic() < deadline:
        assert process.poll() is None, "collect exited before it was stopped: " + process.stderr.read()[-500:]
        time.sleep(0.2)
    return process


def test_killed_collect_leaves_no_loadable_dataset(tmp_path):
    out = tmp_path / "ds"
    process = _collect_until_an_episode_is_staged(out, timeout=60)
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=60)
    assert not out.exists()
    with pytest.raises(Exception):  # noqa: B017 (what LeRobot raises for a missing dataset varies)
        _load(out)
    # the next collect at the same place sweeps the dead run's staging dir
    assert main(_collect(out, episodes=1)) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


def test_sigterm_mid_collect_says_so_removes_its_staging_and_stops_its_workers(tmp_path):
    process = _collect_until_an_episode_is_staged(tmp_path / "ds", "--workers", "2", timeout=90)
    workers = Path(f"/proc/{process.pid}/task/{process.pid}/children").read_text().split()
    assert workers, "collect --workers 2 started no worker processes"
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=60) == 128 + signal.SIGTERM
    assert process.stderr.read().strip().splitlines()[-1] == "stopped: SIGTERM before `collect` finished"
    assert list(tmp_path.iterdir()) == []  # no dataset, and no staging dir left for the next run to sweep
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{pid}").exists() for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(Path(f"/proc/{pid}").exists() for pid in workers), "worker processes outlived collect"


@pytest.mark.parametrize(
    ("embodiment", "task", "mode"), [("panda", "cube_in_bowl", "velocity"), ("so101", "orange_on_plate", "absolute")]
)
def test_a_recorded_demo_replayed_in_its_action_mode_succeeds(embodiment, task, mode, tmp_path):
    """State mode, no DART noise: the action column alone drives the env through the demo again."""
    out = tmp_path / "ds"
    argv = _collect(
        out,
        "--obs-mode",
        "state",
        "--action-noise",
        "0",
        "--action-mode",
        mode,
        episodes=1,
        embodiment=embodiment,
        task=task,
    )
    assert main(argv) == 0
    sidecar = json.loads((out / collect.SIDECAR).read_text())
    assert (sidecar["action_mode"], sidecar["obs_mode"], sidecar["image_size"]) == (mode, "state", None)
    dataset = _load(out)
    assert not [key for key in dataset.features if key.startswith("observation.images")]
    actions = np.stack(dataset.hf_dataset["action"])
    env = make_env(embodiment, task, obs_mode="state", action_mode=mode)
    env.reset(seed=sidecar["seeds"][0])
    for action in actions:
        _, _, terminated, _, info = env.step(action)
    assert terminated and info["success"]


@pytest.mark.parametrize(
    ("mode", "per_step"), [("absolute", 1.0), ("velocity", 15.0)]
)  # velocity: rad of target x 15 Hz
def test_dart_noise_perturbs_the_executed_actions_not_the_labels(mode, per_step):
    env = make_env(EMBODIMENT, TASK, obs_mode="state", action_mode=mode)
    sigma = 0.02
    noisy, clean = collect.rollout(env, 7, sigma), collect.rollout(env, 7)
    assert noisy.success and clean.success
    arm = env._arm
    offset = noisy.executed - noisy.actions  # sigma rad of target per step
    assert np.all(offset[:, ~arm] == 0) and offset[:, arm].std() == pytest.approx(sigma * per_step, rel=0.1)
    np.testing.assert_array_equal(clean.executed, clean.actions)
    n = min(len(noisy.states), len(clean.states))
    assert not np.allclose(noisy.states[:n], clean.states[:n])  # the noise moved the robot off the clean path
    again = collect.rollout(env, 7, sigma)  # seeded by the episode seed
    np.testing.assert_array_equal(again.executed, noisy.executed)
