"""`morphformer eval --ray` on an embedded 2-CPU Ray: the same files as `eval --workers 2`, trial for trial."""

import json

import pytest

from morphformer.cli import main

ray = pytest.importorskip("ray")
TIMING = ("seconds", "out")  # how long it took and where it was written: all that may differ


@pytest.fixture(scope="module")
def embedded_ray():
    from morphformer.cluster import start_embedded

    start_embedded(num_cpus=2)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    from morphformer.testing.checkpoints import random_checkpoint

    return random_checkpoint(tmp_path_factory.mktemp("ckpt"), tasks=("put the cube in the bowl",), frames=20, steps=2)


def _eval(checkpoint, out, *flags):
    argv = ["eval", "--checkpoint", str(checkpoint), "--task", "cube_in_bowl", "--trials", "5"]
    assert main([*argv, "--num-envs", "2", "--max-steps", "12", "--workers", "2", "--out", str(out), *flags]) == 0
    summary = json.loads((out / "summary.json").read_text())
    files = {path.name: path.read_text() for path in sorted(out.glob("trials_*"))}
    return {k: v for k, v in summary.items() if k not in TIMING}, files


def test_eval_on_ray_writes_what_eval_with_as_many_local_workers_writes(embedded_ray, checkpoint, tmp_path):
    local_summary, local_files = _eval(checkpoint, tmp_path / "local")
    ray_summary, ray_files = _eval(checkpoint, tmp_path / "ray", "--ray")
    assert ray_summary == local_summary and ray_files == local_files
    assert list(ray_files) == ["trials_panda_cube_in_bowl.csv", "trials_panda_cube_in_bowl.json"]
    seeds = [int(line.split(",")[0]) for line in ray_files["trials_panda_cube_in_bowl.csv"].splitlines()[1:]]
    assert seeds == [0, 1, 2, 3, 4]  # in seed order, although two actors ran them in two pieces


def test_eval_ray_without_ray_installed_says_how_to_install_it(checkpoint, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(__import__("sys").modules, "ray", None)  # `import ray` raises ImportError
    argv = ["eval", "--checkpoint", str(checkpoint), "--task", "cube_in_bowl", "--trials", "1", "--ray"]
    assert main([*argv, "--out", str(tmp_path / "eval")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: --ray needs Ray, an optional extra: pip install morphformer[ray]"
    assert not (tmp_path / "eval").exists()
