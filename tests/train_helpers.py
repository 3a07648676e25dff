"""Helpers of the tests: config files on the tiny preset and `morphformer` subprocesses."""

import os
import subprocess
import sys
from pathlib import Path

import yaml

TASK = "put the cube in the bowl"
WEIGHTS = {"panda": 8, "so101": 2}


def write_config(path: Path, datasets: dict, **fields) -> Path:
    """A YAML config on the tiny preset: the panda:so101 = 8:2 mixture of `datasets` ({name: root})."""
    config = {
        "preset": "sim_tiny",
        "datasets": [
            {"repo_id": f"local/{n}", "embodiment": n, "root": str(r), "weight": WEIGHTS[n]}
            for n, r in datasets.items()
        ],
        "num_workers": 0,
        "log_interval": 1,
        **fields,
    }
    path.write_text(yaml.safe_dump(config))
    return path


def cli(*args: str) -> subprocess.Popen:
    """`morphformer ...` in a fresh process with one CPU thread (bitwise-reproducible float sums)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "morphformer.cli", *args],
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def launch_two_processes(config: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    """`morphformer train --config C --output O EXTRA` as 2 CPU processes under
    `accelerate launch` (on CPU its multi-process launcher is `--multi_gpu`; the processes pick gloo);
    asserts it exits 0."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    launcher = ["-m", "accelerate.commands.launch", "--multi_gpu", "--num_processes", "2", "--num_machines", "1"]
    options = ["--mixed_precision", "no", "--dynamo_backend", "no"]
    train = ["-m", "morphformer.cli", "train", "--config", str(config), "--output", str(out), *extra]
    done = subprocess.run(
        [sys.executable, *launcher, *options, *train], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return done
