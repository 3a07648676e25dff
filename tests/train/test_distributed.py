"""The same `morphformer train` under `accelerate launch`: 2 CPU processes (gloo DDP)."""

import os
import subprocess
import sys

from train_helpers import write_config


def test_two_process_cpu_run_with_accelerate_launch(tmp_path, datasets):
    config = write_config(tmp_path / "c.yaml", datasets, steps=3, save_interval=3, warmup_steps=1, batch_size=4)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    # On CPU, accelerate's multi-process launcher is `--multi_gpu` (torchrun); the processes pick gloo.
    command = [
        sys.executable,
        "-m",
        "accelerate.commands.launch",
        "--multi_gpu",
        "--num_processes",
        "2",
        "--num_machines",
        "1",
        "--mixed_precision",
        "no",
        "--dynamo_backend",
        "no",
        "-m",
        "morphformer.cli",
        "train",
        "--config",
        str(config),
        "--output",
        str(tmp_path / "run"),
        "--no-progress",
    ]
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    final = tmp_path / "run" / "checkpoints" / "step_00000003"
    assert (final / "rng_state_0.safetensors").is_file() and (
        final / "rng_state_1.safetensors"
    ).is_file()  # both processes took part
    assert done.stdout.count("checkpoint:") == 1  # one report, from the main process
