"""Kill -9 or SIGTERM during `morphformer train`, then `--resume`: the run ends exactly where an uninterrupted one does."""

import json
import os
import signal
import time
from dataclasses import replace

import pytest
import torch
from safetensors.torch import load_file
from train_helpers import cli, write_config

from morphformer.errors import ConfigError
from morphformer.train.checkpoint import STEP_PREFIX, list_checkpoints
from morphformer.train.presets import load_config
from morphformer.train.trainer import lock_run_dir, lr_factor, train

STEPS, SAVE = 16, 4


def _losses(run):
    return [json.loads(line)["loss"] for line in (run / "metrics.jsonl").read_text().splitlines()]


def _trained_steps(run):
    return [int(p.name.removeprefix(STEP_PREFIX)) for p in list_checkpoints(run)]


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM], ids=["kill -9", "SIGTERM"])
def test_a_killed_or_stopped_run_resumes_to_the_uninterrupted_weights(tmp_path, datasets, how):
    config = write_config(
        tmp_path / "config.yaml", datasets, steps=STEPS, save_interval=SAVE, warmup_steps=3, ema_decay=0.9
    )
    reference, interrupted = tmp_path / "reference", tmp_path / "interrupted"
    full = cli("train", "--config", str(config), "--output", str(reference), "--no-progress")

    killed = cli("train", "--config", str(config), "--output", str(interrupted), "--no-progress")
    first = interrupted / "checkpoints" / f"step_{SAVE:08d}"
    deadline = time.monotonic() + 120
    while not first.is_dir() and killed.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert killed.poll() is None, "the run ended before it could be killed: " + killed.stderr.read()[-500:]
    os.kill(killed.pid, how)
    killed.wait()
    saved = _trained_steps(interrupted)
    assert saved and saved[-1] < STEPS  # it really stopped part-way
    if how == signal.SIGKILL:
        assert killed.returncode == -signal.SIGKILL
    else:  # it finished the step it was taking and saved it: nothing trained is lost
        assert killed.returncode == 128 + signal.SIGTERM
        stopped_at = saved[-1]
        assert f"stopped: SIGTERM at step {stopped_at} of {STEPS}" in killed.stderr.read()
        assert len(_losses(interrupted)) == stopped_at  # every step it logged is in its last checkpoint

    resumed = cli("train", "--config", str(config), "--output", str(interrupted), "--resume", "--no-progress")
    assert resumed.wait() == 0, resumed.stderr.read()[-2000:]
    assert full.wait() == 0, full.stderr.read()[-2000:]

    for weights in ("model", "ema"):
        final = f"checkpoints/step_{STEPS:08d}/{weights}.safetensors"
        expected, got = load_file(str(reference / final)), load_file(str(interrupted / final))
        assert expected.keys() == got.keys()
        assert all(torch.equal(expected[k], got[k]) for k in expected), weights
    assert _losses(interrupted) == _losses(reference)  # the same loss curve, step for step
    assert len(_losses(reference)) == STEPS


def test_a_resumed_run_takes_its_new_peak_lr(tmp_path, datasets):
    path = write_config(tmp_path / "c.yaml", datasets, steps=4, save_interval=2, warmup_steps=1, lr=1e-3, min_lr=1e-4)
    config = load_config(str(path), [f"--output_dir={tmp_path / 'run'}"])
    train(config, show_progress=False)
    longer = config.replace(steps=6, lr=5e-3, min_lr=5e-4)  # the steps, lr and schedule may change on resume
    train(longer, resume=True, show_progress=False)
    logged = {row["step"]: row["lr"] for row in map(json.loads, (tmp_path / "run" / "metrics.jsonl").open())}
    assert logged[4] == 1e-3 * lr_factor(4, config)
    assert all(abs(logged[s] - 5e-3 * lr_factor(s, longer)) < 1e-12 for s in (5, 6))


def test_a_second_process_training_into_the_same_folder_stops_before_writing(tmp_path, datasets):
    path = write_config(tmp_path / "c.yaml", datasets, steps=2, save_interval=2, warmup_steps=1)
    run = tmp_path / "run"
    config = load_config(str(path), [f"--output_dir={run}"])
    holder = lock_run_dir(run)  # as another `train` into the same folder would hold it
    with pytest.raises(ConfigError, match=rf"{run} is being trained by another process \(pid {os.getpid()}\)"):
        train(config, show_progress=False)
    assert sorted(p.name for p in run.iterdir()) == [".lock"]  # no config, no metrics, no checkpoint
    holder.close()
    train(config, show_progress=False)
    lock_run_dir(run).close()  # released when train() returned
    assert (run / "checkpoints" / "step_00000002").is_dir()

    def fail(step, checkpoint):
        raise RuntimeError("an evaluation hook failed")

    with pytest.raises(RuntimeError, match="hook failed") as failed:  # the error kept, as a caller's handler would
        train(replace(config, output_dir=str(tmp_path / "failed"), eval_interval=1), on_eval=fail, show_progress=False)
    lock_run_dir(tmp_path / "failed").close()  # released when train() raised, not when its frames are freed
    assert failed.traceback
