"""FSDP2 (`fsdp=true`) against DDP: 2 CPU processes (gloo) under `accelerate launch`, same seed.

One set of runs for the module: DDP to step 4, FSDP to step 4, and FSDP resumed from its step-2
checkpoint to step 4 again. Full-FT (the FSDP use case) with EMA.
"""

import os
import shutil
import subprocess
import sys

import pytest
import torch
from safetensors.torch import load_file
from train_helpers import launch_two_processes, write_config

from morphformer.policy import load_policy

STEPS = 4


def _launch(config, out, *extra):
    done = launch_two_processes(config, out, *extra)
    assert ("(FSDP: sharded per layer)" in done.stderr) == ("fsdp=true" in extra)
    assert ("resuming from" in done.stderr) == ("--resume" in extra)


@pytest.fixture(scope="module")
def runs(tmp_path_factory, datasets):
    tmp = tmp_path_factory.mktemp("fsdp")
    config = write_config(
        tmp / "c.yaml",
        datasets,
        steps=STEPS,
        save_interval=2,
        warmup_steps=1,
        batch_size=4,
        ema_decay=0.9,
        keep_checkpoints=0,
    )
    _launch(config, tmp / "ddp")
    _launch(config, tmp / "fsdp", "fsdp=true")
    shutil.copytree(tmp / "fsdp", tmp / "resumed", ignore=shutil.ignore_patterns(f"step_{STEPS:08d}"))
    _launch(config, tmp / "resumed", "fsdp=true", "--resume")
    return {name: tmp / name / "checkpoints" / f"step_{STEPS:08d}" for name in ("ddp", "fsdp", "resumed")}


def _weights(step_dir, name="model.safetensors"):
    return load_file(str(step_dir / name))


def test_fsdp_checkpoint_is_the_unsharded_model(runs):
    ddp, fsdp = _weights(runs["ddp"]), _weights(runs["fsdp"])
    assert fsdp.keys() == ddp.keys()
    assert all(fsdp[k].shape == ddp[k].shape for k in ddp)
    policy = load_policy(runs["fsdp"])  # loads like any checkpoint
    assert policy.step == STEPS


def test_fsdp_trains_like_ddp(runs):
    """Same batches, same averaged gradients: the weights agree up to float summation order."""
    for name in ("model.safetensors", "ema.safetensors"):
        ddp, fsdp = _weights(runs["ddp"], name), _weights(runs["fsdp"], name)
        moved = max((ddp[k] - _weights(runs["ddp"].parent / "step_00000002", name)[k]).abs().max() for k in ddp)
        assert moved > 1e-4  # the comparison below is not between untrained weights
        for k in ddp:
            torch.testing.assert_close(fsdp[k], ddp[k], atol=2e-6, rtol=1e-5, msg=k)


def test_fsdp_resume_continues_exactly(runs):
    """Weights, EMA and AdamW state of the step-2 checkpoint are sharded back in on resume."""
    for name in ("model.safetensors", "ema.safetensors"):
        fsdp, resumed = _weights(runs["fsdp"], name), _weights(runs["resumed"], name)
        for k in fsdp:
            assert torch.equal(resumed[k], fsdp[k]), k


def test_sharded_gradients_equal_unsharded_with_and_without_checkpointing():
    """The model-level contract under FSDP, gradient checkpointing included (the GPU training path),
    for Full-FT and AP-FT."""
    worker = os.path.join(os.path.dirname(__file__), "fsdp_grads_worker.py")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    command = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", worker]
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.count("gradients equal") == 2
