"""`study run --ray` on an embedded 2-CPU Ray: the tiny two-condition study ends with the files a local run
writes, also when the worker of a training dies after its first checkpoint (Ray runs the task again and
the trainer resumes there), and a study stopped on Ray resumes on Ray."""

import functools
import os
import shutil
import sys

import pytest
from test_runner import SMOKE, _files, _options

from morphformer.cli import main
from morphformer.study import results, runner
from morphformer.study.definitions import STUDIES
from morphformer.train import checkpoint

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def embedded_ray():
    from morphformer.cluster import start_embedded

    start_embedded(num_cpus=2)
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the training hook below runs in Ray's workers
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    options = _options(tmp_path_factory.mktemp("study"), "local")
    runner.run_study(SMOKE, options, log=lambda message: None)
    return options


def _dies_once_after_the_first_checkpoint(marks, job):
    """A training task: notes the step it starts from; baseline's first attempt then kills its worker
    process (os._exit, no clean-up) right after its first checkpoint is complete."""
    run_dir = job.config.run_dir
    with (marks / f"{job.condition.name}.starts").open("a") as f:
        f.write(f"{runner._trained_steps(run_dir) or 0}\n")
    if job.condition.name == "baseline" and not (marks / "killed").exists():

        def exit_after_saving(*args):
            (marks / "killed").touch()
            os._exit(1)

        checkpoint.prune_checkpoints = exit_after_saving
    runner.train_job(job)


@pytest.fixture(scope="module")
def on_ray(embedded_ray, local, tmp_path_factory):
    """The study on Ray, two runs at a time, baseline's training worker killed once."""
    from morphformer.study.ray_backend import RayExecutor

    tmp = tmp_path_factory.mktemp("ray")
    options = _options(tmp, "ray")
    shutil.copytree(local.work / "data", options.work / "data")  # the same demonstrations
    marks = tmp / "marks"
    marks.mkdir()
    executor = RayExecutor(jobs=2, train=functools.partial(_dies_once_after_the_first_checkpoint, marks))
    runner.run_study(SMOKE, options, log=lambda message: None, executor=executor)
    return options, marks


def test_a_study_on_ray_equals_the_local_run(on_ray, local):
    options, _ = on_ray
    assert _files(options) == _files(local)


def test_a_training_whose_worker_died_ran_again_from_its_checkpoint_to_the_same_weights(on_ray, local):
    options, marks = on_ray
    assert (marks / "killed").exists()
    # baseline's second attempt started from the step-2 checkpoint its killed first attempt had saved
    assert (marks / "baseline.starts").read_text().split() == ["0", "2"]
    assert (marks / "kt.starts").read_text().split() == ["0"]
    for condition in SMOKE.conditions:
        on_ray, here = (
            checkpoint.load_weights(checkpoint.step_dir(o.work / condition.name / "seed_0", 4))
            for o in (options, local)
        )
        assert on_ray.keys() == here.keys() and all((on_ray[k] == here[k]).all() for k in on_ray)


def test_study_run_ray_resumes_a_stopped_study_and_then_skips_it(on_ray, local, tmp_path, monkeypatch, capsys):
    finished, _ = on_ray
    options = _options(tmp_path, "cli")
    shutil.copytree(finished.out, options.out)
    shutil.copytree(finished.work, options.work)
    kt = results.seed_dir(options.out, "kt", 0)  # stopped in kt's last block of trials
    trials = results.read_trials(kt / results.TRIALS_FILE)
    results.write_trials(kt / results.TRIALS_FILE, {key: t for key, t in trials.items() if key[0] == 2 or key[3] < 2})
    (kt / results.SUMMARY_FILE).unlink()
    monkeypatch.setitem(STUDIES, SMOKE.name, SMOKE)
    argv = ["study", "run", SMOKE.name, "--out", str(options.out), "--work", str(options.work), "--seeds", "1"]
    assert main([*argv, "--trials", "4", "--ray"]) == 0
    stdout = capsys.readouterr().out
    assert "on Ray: trainings of 1 CPU(s) and 0 GPU(s) each, 2 run(s) at a time" in stdout
    assert "kt seed 0: 2 trials to run (4 recorded already)" in stdout and "seed 0: training" not in stdout
    assert _files(options) == _files(local)
    written = (kt / results.SUMMARY_FILE).stat().st_mtime_ns
    assert main([*argv, "--trials", "4", "--ray"]) == 0
    assert (
        "2 of the 2 runs asked for finished" in capsys.readouterr().out
        and (kt / results.SUMMARY_FILE).stat().st_mtime_ns == written
    )


def test_ray_flags_are_checked_before_ray_starts(capsys):
    assert main(["study", "run", "droid_variants", "--ray", "--ray-train-cpus", "0"]) == 2
    assert "--ray-train-cpus must be >= 1, got 0" in capsys.readouterr().err
