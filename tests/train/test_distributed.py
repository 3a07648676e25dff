"""The same `morphformer train` under `accelerate launch`: 2 CPU processes (gloo DDP)."""

from train_helpers import launch_two_processes, write_config


def test_two_process_cpu_run_with_accelerate_launch(tmp_path, datasets):
    config = write_config(tmp_path / "c.yaml", datasets, steps=3, save_interval=3, warmup_steps=1, batch_size=4)
    done = launch_two_processes(config, tmp_path / "run", "--no-progress")
    final = tmp_path / "run" / "checkpoints" / "step_00000003"
    assert (final / "rng_state_0.safetensors").is_file() and (
        final / "rng_state_1.safetensors"
    ).is_file()  # both processes took part
    assert done.stdout.count("checkpoint:") == 1  # one report, from the main process
