"""The runner: a study of two tiny conditions, stopped mid-training and mid-evaluation and resumed,
ends with the files an uninterrupted run writes, and nothing is computed twice."""

import shutil

import pytest
import torch

from morphformer.errors import StudyError
from morphformer.study import results, runner
from morphformer.study.definitions import Budget, Claim, Condition, Evaluation, Study
from morphformer.train import checkpoint
from morphformer.train.checkpoint_check import validate_checkpoint

SMOKE = Study(
    name="smoke",
    title="two tiny conditions",
    conditions=(
        Condition("baseline", "sim_panda/baseline", "pi0.5", train_tasks=("cube_in_bowl",)),
        Condition("kt", "sim_panda/kt", "KT", train_tasks=("cube_in_bowl",)),
    ),
    budget=Budget(demos=2, train_steps=4, trials=4, curve_points=2, curve_trials=2, calibrated=True),
    overrides=("batch_size=4",),
    evaluation=Evaluation(num_envs=2, block=2, max_steps=10),
    claims=(Claim("kt", ">", "baseline", "KT > baseline"),),
)
# per job: step 2 x 2 trials (1 block), step 4 x 4 trials (2 blocks)
BLOCKS_PER_JOB = 3


class Stop(Exception):
    """Stands in for a kill: raised from inside the run."""


def _options(tmp, name):
    return runner.RunOptions(out=tmp / name / "results", work=tmp / name / "work", seeds=1, trials=4)


def _counting(monkeypatch, name, stop_at=None):
    """Wraps runner.<name>, counting calls; the call number `stop_at` raises Stop instead."""
    calls = []
    original = getattr(runner, name)

    def wrapper(*args, **kwargs):
        calls.append(args)
        if len(calls) == stop_at:
            raise Stop(name)
        return original(*args, **kwargs)

    monkeypatch.setattr(runner, name, wrapper)
    return calls


def _files(options):
    return {
        (c.name, name): (results.seed_dir(options.out, c.name, 0) / name).read_text()
        for c in SMOKE.conditions
        for name in (results.TRIALS_FILE, results.SUMMARY_FILE, results.CONDITION_FILE)
    }


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("study")
    options = _options(tmp, "whole")
    runner.run_study(SMOKE, options, log=lambda message: None)
    return tmp, options


def test_a_run_writes_a_summary_and_every_trial_of_each_condition(uninterrupted):
    _, options = uninterrupted
    for condition in SMOKE.conditions:
        folder = results.seed_dir(options.out, condition.name, 0)
        summary = results.read_summary(folder / results.SUMMARY_FILE)
        assert [step for step, _ in results.read_curve(summary)] == [2, 4]
        assert summary["results"]["panda/cube_in_bowl"]["trials"] == 4
        trials = results.read_trials(folder / results.TRIALS_FILE)
        assert sorted(trials) == [(2, "panda", "cube_in_bowl", s) for s in (0, 1)] + [
            (4, "panda", "cube_in_bowl", s) for s in range(4)
        ]
        assert not list(options.out.rglob("*.safetensors")), "checkpoints stay out of results/"
        assert checkpoint.list_checkpoints(options.work / condition.name / "seed_0")


def test_a_stopped_study_resumes_without_recomputing_and_matches_an_uninterrupted_run(uninterrupted, monkeypatch):
    tmp, whole = uninterrupted
    options = _options(tmp, "stopped")
    shutil.copytree(whole.work / "data", options.work / "data")  # same demonstrations; collecting is not under test

    # 1. killed in the first condition's training, right after its step-2 checkpoint is complete
    prune = checkpoint.prune_checkpoints

    def stop_training(*args):
        raise Stop("train")

    monkeypatch.setattr(checkpoint, "prune_checkpoints", stop_training)
    with pytest.raises(Stop):
        runner.run_study(SMOKE, options, log=lambda message: None)
    run_dir = options.work / "baseline" / "seed_0"
    assert [p.name for p in checkpoint.list_checkpoints(run_dir)] == ["step_00000002"]
    monkeypatch.setattr(checkpoint, "prune_checkpoints", prune)

    # 2. killed in its evaluation: the first block's trials are recorded, the second block raises
    blocks = _counting(monkeypatch, "run_block", stop_at=2)
    with pytest.raises(Stop):
        runner.run_study(SMOKE, options, log=lambda message: None)
    assert [p.name for p in checkpoint.list_checkpoints(run_dir)] == ["step_00000002", "step_00000004"]
    recorded = results.read_trials(results.seed_dir(options.out, "baseline", 0) / results.TRIALS_FILE)
    assert len(recorded) == 2 and not (results.seed_dir(options.out, "baseline", 0) / results.SUMMARY_FILE).exists()

    # 3. resumed to the end: only what was missing runs
    trains = _counting(monkeypatch, "train_job")
    blocks = _counting(monkeypatch, "run_block")
    runner.run_study(SMOKE, options, log=lambda message: None)
    assert [job.condition.name for (job,) in trains] == ["kt"]  # baseline finished training in step 2
    assert len(blocks) == 2 * BLOCKS_PER_JOB - 1
    assert _files(options) == _files(whole)
    for condition in SMOKE.conditions:  # the resumed training ended on the same weights
        resumed, straight = (
            checkpoint.load_weights(checkpoint.step_dir(o.work / condition.name / "seed_0", 4))
            for o in (options, whole)
        )
        assert resumed.keys() == straight.keys() and all(torch.equal(resumed[k], straight[k]) for k in resumed)

    # 4. once more: everything is skipped
    runner.run_study(SMOKE, options, log=lambda message: None)
    assert len(trains) == 1 and len(blocks) == 2 * BLOCKS_PER_JOB - 1


def test_a_deleted_summary_is_rebuilt_from_the_trials_without_training_or_trials(uninterrupted, monkeypatch):
    tmp, whole = uninterrupted
    options = _options(tmp, "rebuilt")
    shutil.copytree(whole.out, options.out)  # results only: no checkpoints, no data
    expected = _files(options)
    (results.seed_dir(options.out, "kt", 0) / results.SUMMARY_FILE).unlink()
    trains, blocks = _counting(monkeypatch, "train_job"), _counting(monkeypatch, "run_block")
    runner.run_study(SMOKE, options, log=lambda message: None)
    assert not trains and not blocks
    assert _files(options) == expected


def test_results_made_with_another_configuration_are_refused_before_any_work(uninterrupted, monkeypatch):
    tmp, whole = uninterrupted
    options = _options(tmp, "changed")
    shutil.copytree(whole.out, options.out)
    changed = Study(**{**SMOKE.__dict__, "overrides": ("batch_size=2",)})
    collects = []
    monkeypatch.setattr(runner, "collect_datasets", lambda *a: collects.append(a))
    with pytest.raises(
        StudyError, match=r"another configuration \(first difference: train.batch_size: 4 then, 2 now\)"
    ):
        runner.run_study(changed, options, log=lambda message: None)
    assert not collects


def test_blocks_are_fixed_runs_of_seeds_and_recorded_ones_are_not_run_again():
    job = runner.plan(SMOKE, runner.RunOptions(out=results.Path("r"), work=results.Path("w"), seeds=1, trials=5))[0]
    task = ("panda", "cube_in_bowl")
    assert job.points == ((2, 2), (4, 5))
    assert runner.blocks_to_run(job, {}) == [(2, task, (0, 1)), (4, task, (0, 1)), (4, task, (2, 3)), (4, task, (4,))]
    done = {(4, *task, s): None for s in (0, 1, 2)}
    assert runner.blocks_to_run(job, done) == [(2, task, (0, 1)), (4, task, (3,)), (4, task, (4,))]


def test_the_report_of_a_run_has_its_table_curves_and_verdicts(uninterrupted):
    from morphformer.study.report import write_report

    _, options = uninterrupted
    text = write_report(SMOKE, options.out).read_text()
    assert "| Condition | Avg | panda/cube_in_bowl |" in text and "| KT | " in text
    assert 'KT > pi0.5 (paper: "KT > baseline"): **' in text
    assert (options.out / "curves_panda.png").stat().st_size > 0 and "![curves_panda](curves_panda.png)" in text


def test_trials_do_not_depend_on_the_number_of_worker_processes(uninterrupted):
    _, options = uninterrupted
    job = runner.plan(SMOKE, options)[1]
    recorded = results.read_trials(job.results_dir / results.TRIALS_FILE)
    blocks = runner.blocks_to_run(job, {})
    again = {}
    runner.evaluate_blocks(
        job, blocks, 2, lambda block, trials: again.update({(block[0], *block[1], t.seed): t for t in trials})
    )
    assert again == recorded


def test_a_run_can_be_limited_to_some_conditions_such_as_the_baseline_for_calibration():
    options = runner.RunOptions(
        out=results.Path("r"), work=results.Path("w"), seeds=2, trials=4, conditions=("baseline",)
    )
    assert [job.label for job in runner.plan(SMOKE, options)] == ["baseline seed 0", "baseline seed 1"]
    with pytest.raises(StudyError, match="has no condition kt_mix; its conditions: baseline, kt"):
        runner.plan(
            SMOKE,
            runner.RunOptions(out=results.Path("r"), work=results.Path("w"), seeds=1, trials=4, conditions=("kt_mix",)),
        )


TINY_BASE = Study(
    name="tiny_base",
    title="a tiny base",
    conditions=(Condition("base", "sim_panda/baseline", "pi0.5 base", train_tasks=("can_in_mug",)),),
    budget=Budget(demos=2, train_steps=2, trials=2, calibrated=True),
    overrides=("batch_size=4", "prompts=[put the cube in the bowl]"),
    evaluation=Evaluation(num_envs=2, block=2, max_steps=5),
)
ON_BASE = Study(
    name="on_base",
    title="two conditions fine-tuned from the tiny base",
    conditions=(
        Condition("baseline", "sim_panda/baseline", "pi0.5", train_tasks=("cube_in_bowl",)),
        Condition(
            "kt", "sim_panda/kt", "KT", overrides=("--model.morphology.kt_gate=true",), train_tasks=("cube_in_bowl",)
        ),
    ),
    budget=Budget(demos=4, subset=0.5, train_steps=2, trials=2, calibrated=True),
    overrides=("batch_size=4", "--finetune=apft"),
    evaluation=Evaluation(num_envs=2, block=2, max_steps=5),
    base="tiny_base",
)


def test_a_study_on_a_base_builds_the_base_once_and_fine_tunes_every_condition_from_it(tmp_path, monkeypatch):
    from morphformer.study import definitions

    monkeypatch.setitem(definitions.STUDIES, "tiny_base", TINY_BASE)
    options = runner.RunOptions(
        out=tmp_path / "results" / "on_base", work=tmp_path / "work" / "on_base", seeds=1, trials=2
    )
    trainings = _counting(monkeypatch, "train_job")
    runner.run_study(ON_BASE, options, log=lambda message: None)
    assert [job.condition.name for (job,) in trainings] == ["base", "baseline", "kt"]
    assert (tmp_path / "results" / "tiny_base" / "base" / "seed_0" / results.SUMMARY_FILE).is_file()
    base = validate_checkpoint(tmp_path / "work" / "tiny_base" / "base" / "seed_0")
    base_weights = {**base.weights, **(base.ema or {})}  # the weights the base is evaluated with
    for (job,) in trainings[1:]:
        assert job.config.init_weights == str(tmp_path / "work" / "tiny_base" / "base" / "seed_0")
        assert [d.episode_fraction for d in job.config.datasets] == [0.5]
        trained = checkpoint.load_weights(checkpoint.resolve_checkpoint(job.config.run_dir))
        key = "vlm.layers.0.self_attn.q_proj.weight"  # frozen under AP-FT: exactly the base's
        assert torch.equal(trained[key], base_weights[key])
    runner.run_study(ON_BASE, options, log=lambda message: None)  # finished: nothing is trained again
    assert len(trainings) == 3


def test_a_fresh_clone_starts_from_the_shipped_base_checkpoint_else_retrains_it_and_checks_its_trials(
    tmp_path, monkeypatch
):
    """Results are committed, the work folder is not. A base ships its latest checkpoint in its
    results, so a fresh clone fine-tunes from it untrained; without it, the study retrains the base
    (its recorded files untouched) and re-runs its final trials: on the same machine and build they
    are the recorded ones, trial for trial."""
    import json

    from morphformer.study import definitions

    monkeypatch.setitem(definitions.STUDIES, "tiny_base", TINY_BASE)
    monkeypatch.setitem(definitions.STUDIES, "on_base", ON_BASE)
    options = runner.RunOptions(
        out=tmp_path / "results" / "on_base", work=tmp_path / "work" / "on_base", seeds=1, trials=2
    )
    runner.run_study(ON_BASE, options, log=lambda message: None)
    base_results = tmp_path / "results" / "tiny_base" / "base" / "seed_0"
    base_work = tmp_path / "work" / "tiny_base" / "base" / "seed_0"
    shipped = checkpoint.list_checkpoints(base_results)
    assert [p.name for p in shipped] == [p.name for p in checkpoint.list_checkpoints(base_work)][-1:]
    recorded = {path.name: path.read_text() for path in base_results.iterdir() if path.is_file()}

    def fresh_clone():
        shutil.rmtree(tmp_path / "work")  # no datasets, no checkpoints
        shutil.rmtree(options.out)
        return _counting(monkeypatch, "train_job")

    trainings = fresh_clone()
    runner.run_study(ON_BASE, options, log=lambda message: None)
    assert [job.condition.name for (job,) in trainings] == ["baseline", "kt"]  # the base restored, not retrained
    assert [p.name for p in checkpoint.list_checkpoints(base_work)] == [shipped[-1].name]

    shutil.rmtree(base_results / "checkpoints")  # results from before bases shipped their checkpoint
    trainings, messages = fresh_clone(), []
    runner.run_study(ON_BASE, options, log=messages.append)
    assert [job.condition.name for (job,) in trainings] == ["base", "baseline", "kt"]
    assert {name: (base_results / name).read_text() for name in recorded} == recorded
    check = json.loads((base_results / runner.REBUILD_FILE).read_text())
    assert check["trials"] == TINY_BASE.budget.trials and check["identical"] == check["trials"]
    assert check["differing"] == [] and any("as recorded" in m for m in messages)
    assert checkpoint.list_checkpoints(base_results)  # shipped again
    runner.run_study(ON_BASE, options, log=lambda message: None)  # weights there now: nothing retrained
    assert len(trainings) == 3
    # retrained on another build: the base is not the recorded one, and no study mixes the two
    (base_results / runner.REBUILD_FILE).write_text(json.dumps({**check, "identical": check["trials"] - 1}))
    with pytest.raises(StudyError, match="not the base its results record"):
        runner.run_study(ON_BASE, options, log=lambda message: None)


def test_the_estimate_prices_an_ap_ft_step_below_a_full_ft_step():
    from morphformer.study.definitions import DROID_VARIANTS, DROID_VARIANTS_APFT

    for study, per_step in (
        (DROID_VARIANTS_APFT, runner.COSTS.per_apft_train_step),
        (DROID_VARIANTS, runner.COSTS.per_train_step),
    ):
        jobs = runner.plan(study, runner.RunOptions(results.Path("results"), results.Path("runs"), 2, 10))
        assert runner.estimate(study, 2, 10)["train"] == pytest.approx(per_step * sum(j.config.steps for j in jobs))
    assert runner.COSTS.per_apft_train_step < runner.COSTS.per_train_step


def test_the_time_left_prices_each_job_s_steps_by_its_fine_tuning():
    from morphformer.study.definitions import DROID_VARIANTS, DROID_VARIANTS_APFT

    options = runner.RunOptions(results.Path("results"), results.Path("runs"), 1, 10)
    jobs = [runner.plan(DROID_VARIANTS_APFT, options)[0], runner.plan(DROID_VARIANTS, options)[0]]
    left = runner.seconds_left(jobs, [{"train": 100, "trial": 3}, {"train": 10, "trial": 0}])
    costs = runner.COSTS
    assert left == pytest.approx(
        {"train": 100 * costs.per_apft_train_step + 10 * costs.per_train_step, "trial": 3 * costs.per_trial}
    )
