"""The unseen-robot study (issue 31): robots held out of a base of several conditions and seeds,
zero-shot rows that evaluate the base untrained, rows with a seeded number of demonstrations, and a
tiny end-to-end run of all three on a generated arm named by name."""

import json
from pathlib import Path

import pytest
import torch

from morphformer.errors import StudyError
from morphformer.study import definitions, results, runner
from morphformer.study.definitions import STUDIES, Budget, Condition, Evaluation, Study
from morphformer.train.presets import UNSEEN_HELD_OUT_ROBOTS, UNSEEN_TRAIN_ARMS, get_config

UNSEEN = STUDIES["unseen_robot"]


def _plan(study, seeds, work=Path("runs/study/x"), **kwargs):
    return runner.plan(study, runner.RunOptions(out=Path("results/x"), work=work, seeds=seeds, trials=10, **kwargs))


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MORPHFORMER_CACHE", str(tmp_path / "cache"))  # generated arms' URDFs, not in ~/.cache


def test_the_held_out_robots_are_never_in_the_base_and_the_reference_arms_are():
    base = {d.embodiment for d in get_config("sim_unseen_base").datasets}
    assert {"panda", "so101", "g1_dex1"} < base and len(base - {"panda", "so101", "g1_dex1"}) == 16
    held_out = {e for job in _plan(UNSEEN, 1) if "train_arms" not in job.condition.name for e, _ in job.tasks}
    assert held_out == set(UNSEEN_HELD_OUT_ROBOTS) and {"ur5e", "iiwa"} <= held_out and not held_out & base
    assert len([e for e in held_out if e.startswith("generated_")]) == 8
    reference = {e for job in _plan(UNSEEN, 1) if "train_arms" in job.condition.name for e, _ in job.tasks}
    assert reference == set(UNSEEN_TRAIN_ARMS) and len(reference) == 8 and reference < base


def test_the_bases_tokenizer_covers_every_prompt_and_its_model_fits_every_robot():
    from morphformer.sim.tasks import get_task
    from morphformer.train.bindings import load_embodiments

    base = get_config("sim_unseen_base/kt_mix_film")
    prompts = set(base.prompts)
    for study in (STUDIES["unseen_base"], UNSEEN):
        for job in _plan(study, 1):
            assert {get_task(e, t).instruction for e, t in job.tasks} <= prompts, job.label
    robots = load_embodiments(base)  # checks every robot's action joints against the model's action dims
    assert max(e.num_joints for e in robots.values()) == 16  # the G1; a generated arm has <= 7 + 1
    assert max(len(e.joints) for n, e in robots.items() if n.startswith("generated_")) <= 8
    assert len(load_embodiments(get_config("sim_unseen_held_out"))) == 10


def test_the_base_is_a_second_stage_of_sim_base_and_a_cycle_of_bases_is_refused(monkeypatch):
    for job in _plan(STUDIES["unseen_base"], 3):  # both variants, every seed, from sim_base's one run
        assert job.config.init_weights == "runs/study/sim_base/base/seed_0" and job.config.finetune == "full"
        assert job.made_with()["train"]["init_weights"] == "study sim_base"
        assert job.config.model.morphology.kt_gate == (job.condition.name == "kt_mix_film")
    cyclic = Study("a", "t", (Condition("c", "sim_panda/baseline", "c"),), Budget(1, 10, 1), base="b")
    monkeypatch.setitem(STUDIES, "a", cyclic)
    monkeypatch.setitem(STUDIES, "b", Study("b", "t", cyclic.conditions, cyclic.budget, base="a"))
    with pytest.raises(StudyError, match="its bases form a cycle"):
        _plan(cyclic, 1)


def test_every_row_fine_tunes_from_its_variants_base_seed_or_from_scratch_on_the_seeds_demos():
    from morphformer.data.dataset import select_episodes

    draws = {}
    for job in _plan(UNSEEN, 3):
        c, config = job.condition, job.config
        variant = c.name.split("_base_")[0].split("_scratch_")[0].split("_train_arms_")[0]
        assert variant in ("baseline", "kt_mix_film")
        assert (config.model.morphology.encoder == "lin_swiglu_lin") == (variant == "kt_mix_film")
        assert config.finetune == "full"
        if c.from_scratch:
            assert not config.init_weights and not job.made_with()["train"]["init_weights"]
        else:  # base seed k % 3 of the variant's own base condition
            assert config.init_weights == f"runs/study/unseen_base/{variant}/seed_{job.seed}"
            assert job.made_with()["train"]["init_weights"] == f"study unseen_base {variant} seed {job.seed}"
        if c.evaluate_only:
            assert config.steps == 0 and job.points == ((0, 10),) and job.made_with()["steps"] == [0]
            assert "evaluate_only" in job.made_with()
            assert {d.episode_fraction for d in config.datasets} == {1.0}  # statistics from every demo
            continue
        assert config.steps == UNSEEN.budget.train_steps and "evaluate_only" not in job.made_with()
        for d in config.datasets:
            draw = tuple(select_episodes(UNSEEN.budget.demos, d.episode_fraction, d.episode_seed) or range(50))
            assert len(draw) == c.demos and d.episode_seed == (job.seed if c.demos < UNSEEN.budget.demos else 0)
            draws.setdefault((c.demos, job.seed), set()).add(draw)
    assert all(len(d) == 1 for d in draws.values())  # both variants, from the base or not: the same demos
    assert draws[(10, 0)] != draws[(10, 1)]


def test_the_comparisons_pair_the_variants_at_every_number_of_demos_and_the_base_with_scratch():
    pairs = {(c.left, c.right) for c in UNSEEN.comparisons}
    for n in (0, 10, 25, 50):
        assert (f"kt_mix_film_base_{n}", f"baseline_base_{n}") in pairs
    assert ("kt_mix_film_train_arms_0", "baseline_train_arms_0") in pairs
    for v in ("baseline", "kt_mix_film"):
        assert {(f"{v}_base_{n}", f"{v}_scratch_{n}") for n in (10, 25, 50)} <= pairs
    assert len(pairs) == len(UNSEEN.comparisons) == 8 + 6


# ---- a base of several conditions and seeds; zero-shot rows ------------------------------------

TWO_BASES = Study(
    name="two_bases",
    title="a base of two conditions and two seeds",
    conditions=(
        Condition("baseline", "sim_panda/baseline", "pi0.5", train_tasks=("can_in_mug",)),
        Condition("kt", "sim_panda/kt", "KT", train_tasks=("can_in_mug",)),
    ),
    budget=Budget(demos=2, train_steps=2, trials=2, calibrated=True),
    seeds=2,
    overrides=("batch_size=4", "prompts=[put the cube in the bowl]"),
    evaluation=Evaluation(num_envs=2, block=2, max_steps=5),
)
_ARM = "generated_s3_d7"  # HELD_OUT_ARMS[0]
ON_TWO_BASES = Study(
    name="on_two_bases",
    title="zero-shot, fine-tuned and from-scratch rows on a held-out generated arm",
    conditions=(
        Condition("kt_zero", "test_arm/kt", "KT, zero-shot", base_condition="kt", demos=0),
        Condition("baseline_ft", "test_arm/baseline", "pi0.5, 1 demo", demos=1),
        Condition("kt_scratch", "test_arm/kt", "KT, from scratch", from_scratch=True, demos=1),
    ),
    budget=Budget(demos=2, train_steps=2, trials=2, calibrated=True),
    overrides=("batch_size=4",),
    evaluation=Evaluation(num_envs=2, block=2, max_steps=5),
    base="two_bases",
)


@pytest.fixture
def registered(monkeypatch):
    """The two tiny studies in the registry, and presets of the generated arm's can_in_mug."""
    from morphformer.train import presets

    monkeypatch.setitem(definitions.STUDIES, "two_bases", TWO_BASES)
    arm = (presets.sim_dataset(_ARM, "can_in_mug"),)
    for variant in ("baseline", "kt"):
        monkeypatch.setitem(
            presets.PRESETS, f"test_arm/{variant}", presets.PRESETS[f"sim_panda/{variant}"].replace(datasets=arm)
        )


def test_fine_tune_seed_k_starts_from_base_seed_k_mod_its_seeds_and_only_the_needed_base_runs_are_built(registered):
    jobs = {(j.condition.name, j.seed): j for j in _plan(ON_TWO_BASES, 3)}
    assert jobs[("kt_zero", 2)].config.init_weights == "runs/study/two_bases/kt/seed_0"
    assert jobs[("kt_zero", 1)].made_with()["train"]["init_weights"] == "study two_bases kt seed 1"
    assert jobs[("baseline_ft", 1)].config.init_weights == "runs/study/two_bases/baseline/seed_1"  # the reference
    assert not jobs[("kt_scratch", 0)].config.init_weights
    options = runner.RunOptions(Path("results/x"), Path("runs/study/x"), 3, 2)
    base, base_runs = runner.base_options(ON_TWO_BASES, options)
    assert base is TWO_BASES and base_runs.seeds == 2 and base_runs.conditions == ("kt", "baseline")
    only_scratch = runner.RunOptions(Path("results/x"), Path("runs/study/x"), 3, 2, conditions=("kt_scratch",))
    assert runner.base_options(ON_TWO_BASES, only_scratch)[1].conditions == ()  # nothing of the base
    with pytest.raises(StudyError, match="base_condition 'kt_mix' is no condition of two_bases"):
        _plan(
            Study(
                **{
                    **ON_TWO_BASES.__dict__,
                    "conditions": (Condition("x", "test_arm/kt", "x", base_condition="kt_mix"),),
                }
            ),
            1,
        )


def test_a_zero_shot_row_plans_no_training_and_rows_without_a_base_are_refused(registered):
    (zero,) = [j for j in _plan(ON_TWO_BASES, 1) if j.condition.evaluate_only]
    assert zero.config.steps == 0 and runner.remaining_units(zero) == {"train": 0, "trial": 10}
    assert runner.needs_training(zero)  # step 0 is written (untrained) before its trials
    whole = runner.estimate(ON_TWO_BASES, 1, 2)
    assert whole["train"] == runner.COSTS.per_train_step * 2 * 2  # the two rows that train
    for bad in (
        dict(demos=0, from_scratch=True),
        dict(demos=-1),
        dict(base_condition="kt", from_scratch=True, demos=1),
    ):
        with pytest.raises(StudyError):
            Condition("x", "test_arm/kt", "x", **bad)
    with pytest.raises(StudyError, match="need a study `base`"):
        Study(**{**ON_TWO_BASES.__dict__, "base": None})
    with pytest.raises(StudyError, match="demos 3 > the budget's 2"):
        Study(**{**ON_TWO_BASES.__dict__, "conditions": (Condition("x", "test_arm/kt", "x", demos=3),)})


def test_a_tiny_run_builds_both_bases_evaluates_the_zero_shot_row_untrained_and_fine_tunes_the_others(
    registered, tmp_path, monkeypatch
):
    from morphformer.train import checkpoint
    from morphformer.train.checkpoint_check import validate_checkpoint

    options = runner.RunOptions(tmp_path / "results" / "on", tmp_path / "work" / "on", seeds=1, trials=2)
    trainings = []
    train_job = runner.train_job
    monkeypatch.setattr(runner, "train_job", lambda job: (trainings.append(job.label), train_job(job)))
    runner.run_study(ON_TWO_BASES, options, log=lambda message: None)  # one seed: base seed 0 of each
    assert trainings == ["baseline seed 0", "kt seed 0", "kt_zero seed 0", "baseline_ft seed 0", "kt_scratch seed 0"]

    zero_dir = tmp_path / "work" / "on" / "kt_zero" / "seed_0"
    zero = validate_checkpoint(checkpoint.step_dir(zero_dir, 0))
    base = validate_checkpoint(tmp_path / "work" / "two_bases" / "kt" / "seed_0")
    base_weights = {**base.weights, **(base.ema or {})}  # what the base is evaluated with
    assert all(torch.equal(zero.weights[k], base_weights[k]) for k in zero.weights)  # untrained
    assert set(zero.norm_stats) == {_ARM} and set(base.norm_stats) == {"panda"}
    assert zero.tokenizer.ids == base.tokenizer.ids
    folder = results.seed_dir(options.out, "kt_zero", 0)
    summary = results.read_summary(folder / results.SUMMARY_FILE)
    assert [step for step, _ in results.read_curve(summary)] == [0]
    assert {key[:3] for key in results.read_trials(folder / results.TRIALS_FILE)} == {(0, _ARM, "can_in_mug")}
    made = json.loads((folder / results.CONDITION_FILE).read_text())
    assert made["evaluate_only"] and made["train"]["steps"] == 0 and made["train"]["datasets"][0]["embodiment"] == _ARM
    scratch = json.loads((results.seed_dir(options.out, "kt_scratch", 0) / results.CONDITION_FILE).read_text())
    assert not scratch["train"]["init_weights"]
    runner.run_study(ON_TWO_BASES, options, log=lambda message: None)  # finished: nothing runs again
    assert len(trainings) == 5


# ---- the report: SR against demonstrations, zero-shot, data efficiency --------------------------


def test_the_demonstrations_to_reach_a_target_interpolate_linearly_between_the_measured_points():
    from morphformer.study.report_transfer import demos_to_reach

    points = [(0, 0.1), (10, 0.3), (25, 0.5), (50, 0.7)]
    assert demos_to_reach(points, 0.4) == pytest.approx(17.5)
    assert demos_to_reach(points, 0.5) == pytest.approx(25.0)
    assert demos_to_reach(points, 0.05) == 0.0  # the first point is there already
    assert demos_to_reach(points, 0.8) is None  # never: "> 50"
    assert demos_to_reach([(10, 0.6), (25, 0.4), (50, 0.7)], 0.5) == 10.0  # where it is first reached
    assert demos_to_reach([(10, 0.6), (25, 0.4), (50, 0.7)], 0.65) == pytest.approx(25 + 0.25 / 0.3 * 25)


# the pooled SR per family at each number of demos; seed 0 scores +10 points, seed 1 -10
_SR = {
    "baseline_base": {0: 0.1, 10: 0.3, 25: 0.5, 50: 0.7},
    "kt_mix_film_base": {0: 0.2, 10: 0.6, 25: 0.7, 50: 0.8},
    "baseline_scratch": {10: 0.2, 25: 0.4, 50: 0.6},
    "kt_mix_film_scratch": {10: 0.2, 25: 0.4, 50: 0.6},
    "baseline_train_arms": {0: 0.5},
    "kt_mix_film_train_arms": {0: 0.6},
}
_HELD_OUT = ("ur5e", "iiwa", "generated_s3_d7", "generated_s6_d5")


def _write_results(out):
    from morphformer.evaluate.rollout import TaskResult, TrialResult

    for family, by_demos in _SR.items():
        robots = UNSEEN_TRAIN_ARMS[:2] if "train_arms" in family else _HELD_OUT
        for demos, sr in by_demos.items():
            condition = UNSEEN.condition(f"{family}_{demos}")
            step = runner.evaluated_steps(UNSEEN, condition)[-1]
            for seed, shift in ((0, 0.1), (1, -0.1)):
                wins = round(10 * (sr + shift))
                trials = {
                    (step, robot, "can_in_mug", s): TrialResult(s, s < wins, None, 5)
                    for robot in robots
                    for s in range(10)
                }
                folder = results.seed_dir(out, condition.name, seed)
                results.write_trials(folder / results.TRIALS_FILE, trials)
                rows = {
                    (robot, "can_in_mug"): TaskResult(
                        robot, "can_in_mug", tuple(trials[(step, robot, "can_in_mug", s)] for s in range(10)), 8
                    )
                    for robot in robots
                }
                header = {"trials": 10, "curve_trials": None, "budget_calibrated": False}
                results.write_summary(folder / results.SUMMARY_FILE, header, [(step, rows)])


def test_the_report_plots_sr_against_demos_tables_zero_shot_and_states_the_data_efficiency(tmp_path):
    from morphformer.study.report import write_report
    from morphformer.study.report_transfer import GENERATED, curve, families, panels, read_outcomes

    _write_results(tmp_path)
    outcomes = read_outcomes(UNSEEN, tmp_path)
    assert panels(outcomes) == [GENERATED, "iiwa", "ur5e"]  # the training arms are generated arms too
    (point,) = [p for p in curve(outcomes, families(UNSEEN)["kt_mix_film_base"], GENERATED) if p.demos == 10]
    assert point.mean == pytest.approx(0.6) and set(point.per_seed) == {0, 1}
    # two seeds at 0.7 and 0.5: half-width t_{0.975, 1} * SD / sqrt(2) = 12.71 * 0.1414 / 1.414
    assert point.half_width == pytest.approx(12.706 * 0.1, rel=1e-3)
    text = write_report(UNSEEN, tmp_path).read_text()
    assert (tmp_path / "sr_vs_demos.png").stat().st_size > 0 and "![sr_vs_demos](sr_vs_demos.png)" in text
    assert "| Zero-shot | generated arms | iiwa | ur5e |" in text
    assert "| pi0.5, from the base, 0 demos (zero-shot) | 10.0 ± " in text
    # KT + Mix + FiLM - pi0.5 at 0 demos: +10 points on every seed, so an interval of width 0
    assert "+10.0 [+10.0, +10.0]" in text
    assert "reach the SR of pi0.5, from scratch with 50 demonstrations on the held-out generated arms (60.0 %" in text
    assert (
        "| pi0.5, from the base | 37.5 |" in text
        and "| KT + Mix + FiLM (lin_swiglu_lin), from the base | 10.0 |" in text
    )
    assert "| pi0.5, from scratch | 50.0 |" in text
