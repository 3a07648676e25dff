"""The nine studies as data: each condition builds a valid training config, conditions differ in
what they name only, and the claims refer to the study's own rows."""

from pathlib import Path

import pytest

from morphformer.errors import StudyError
from morphformer.model import MorphologyConfig
from morphformer.study.definitions import STUDIES, Budget, Claim, Comparison, Condition, Study, get_study
from morphformer.study.runner import RunOptions, data_needs, plan

HEADLINE_TABLES_FIRST = [
    "droid_variants",
    "multi_embodiment",
    "g1_variants",
    "chunks",
    "akt",
    "bias_init",
    "encoders",
    "film_axis_frame",
    "env_state_input",
]
PAPER_PROTOCOL = ["sim_base", "droid_variants_apft", "multi_embodiment_apft", "g1_variants_base", "so101_low_data"]
UNSEEN = ["unseen_base", "unseen_robot"]
BASES = {study.base for study in STUDIES.values() if study.base}


def _jobs(study):
    return plan(study, RunOptions(out=Path("results"), work=Path("runs"), seeds=1, trials=study.budget.trials))


def test_the_from_scratch_studies_come_first_then_the_paper_protocol():
    assert list(STUDIES) == HEADLINE_TABLES_FIRST + PAPER_PROTOCOL + UNSEEN


@pytest.mark.parametrize("name", HEADLINE_TABLES_FIRST + PAPER_PROTOCOL + UNSEEN)
def test_every_condition_is_a_valid_config_and_no_two_train_the_same_model(name):
    jobs = _jobs(STUDIES[name])
    configs = [
        (
            job.config.model,
            job.config.init_weights,
            job.config.steps,
            [(d.embodiment, d.root, d.episode_fraction) for d in job.config.datasets],
        )
        for job in jobs
    ]
    assert len({repr(c) for c in configs}) == len(jobs)
    for job in jobs:  # one budget for every row (a zero-shot row trains none of it)
        steps = 0 if job.condition.evaluate_only else STUDIES[name].budget.train_steps
        assert job.config.steps == steps and job.points[-1] == (steps, STUDIES[name].budget.trials)


def test_the_headline_studies_train_two_seeds_and_a_calibrated_budget_says_how_it_was_chosen():
    assert STUDIES["droid_variants"].seeds >= 2 and STUDIES["multi_embodiment"].seeds >= 2
    for study in STUDIES.values():
        if study.name in BASES:  # a base trains to its plateau, not into the band
            assert "plateau" in study.budget.note
        elif study.budget.calibrated:  # docs/design/study.md: on the reference alone, its SR within 30-70 %
            assert "baseline alone" in study.budget.note and "%" in study.budget.note, study.name
        else:
            assert study.budget.note, study.name


def test_the_ablations_change_only_the_field_they_ablate():
    chunks = {job.condition.name: job.config.model.morphology for job in _jobs(STUDIES["chunks"])}
    assert {name: m.chunks for name, m in chunks.items()} == {"g1": 1, "g2": 2, "g4": 4, "g8": 8, "g16": 16}
    assert len({(m.topology, m.film) for m in chunks.values()}) == 1
    inits = {job.condition.name: job.config.model.morphology for job in _jobs(STUDIES["bias_init"])}
    assert [inits[f"soft_{i}"].topology_init for i in ("zero", "hard", "mix", "linear")] == [
        "zero",
        "hard",
        "mix",
        "linear",
    ]
    frames = [job.config.model.morphology.axis_frame for job in _jobs(STUDIES["film_axis_frame"])]
    assert frames == ["joint", "base"]
    inputs = {job.condition.name: job.config.model for job in _jobs(STUDIES["env_state_input"])}
    assert (inputs["token"].env_state_dim, inputs["token"].env_state_in_prompt) == (14, False)
    assert (inputs["prompt"].env_state_dim, inputs["prompt"].env_state_in_prompt) == (0, True)
    assert inputs["prompt"].replace(env_state_dim=14, env_state_in_prompt=False) == inputs["token"]
    assert inputs["token"].morphology == MorphologyConfig()  # the baseline


def test_multi_embodiment_trains_each_robot_alone_on_the_mixtures_budget():
    jobs = {job.condition.name: job for job in _jobs(STUDIES["multi_embodiment"])}
    assert list(jobs["mix_baseline"].tasks) == [
        ("panda", t) for t in ("cube_in_bowl", "can_in_mug", "banana_in_bin")
    ] + [("so101", "orange_on_plate")]
    assert jobs["so101_baseline"].tasks == (("so101", "orange_on_plate"),)
    assert {e for e, _ in jobs["panda_kt_mix_film"].tasks} == {"panda"}
    assert len({(job.config.steps, job.points) for job in jobs.values()}) == 1
    assert len(jobs["mix_baseline"].points) >= 4  # SR at 4+ points during training


def test_datasets_are_recorded_in_the_action_mode_their_binding_reads():
    needs = data_needs(_jobs(STUDIES["multi_embodiment"]))
    assert needs[("panda", "cube_in_bowl")].action_mode == "absolute"  # position targets, read as `delta`
    assert needs[("so101", "orange_on_plate")].action_mode == "absolute"
    assert {need.obs_mode for need in needs.values()} == {"state"}


def test_multi_embodiment_measures_each_robots_transfer_for_both_variants():
    study = STUDIES["multi_embodiment"]
    pairs = {(c.left, c.right, c.metric) for c in study.comparisons}
    assert pairs == {
        ("mix_baseline", "panda_baseline", "panda"),
        ("mix_baseline", "so101_baseline", "so101"),
        ("mix_kt_mix_film", "panda_kt_mix_film", "panda"),
        ("mix_kt_mix_film", "so101_kt_mix_film", "so101"),
    }
    assert [(c.op, c.metric) for c in study.claims] == [
        (">", "panda"),
        (">=", "so101"),
    ]  # appendix: comparable on SO101


def test_a_claim_must_name_conditions_of_its_study():
    rows = (Condition("a", "sim_panda/baseline", "A"), Condition("b", "sim_panda/kt", "B"))
    budget = Budget(demos=1, train_steps=4, trials=1)
    with pytest.raises(StudyError, match="names 'c', not one of its conditions"):
        Study("s", "t", rows, budget, claims=(Claim("a", ">", "c", "A > C"),))
    with pytest.raises(StudyError, match="comparison d > a names 'd'"):
        Study("s", "t", rows, budget, comparisons=(Comparison("d", "a", "D against A"),))
    with pytest.raises(StudyError, match="operator"):
        Claim("a", "=>", "b", "A => B")
    with pytest.raises(StudyError, match="not a multiple of curve_points 3"):
        Budget(demos=1, train_steps=4, trials=1, curve_points=3, curve_trials=1)


def test_an_unknown_study_names_the_known_ones():
    with pytest.raises(StudyError, match="unknown study 'droid'; choose from droid_variants, multi_embodiment"):
        get_study("droid")


# Each ablation's row that trains exactly a row of the headline study whose budget it takes (the
# row its budget note quotes).
BORROWED_BUDGETS = {
    "chunks": ("g1", "droid_variants", "kt_mix_film"),
    "akt": ("m0", "droid_variants", "kt_mix"),
    "bias_init": ("soft_hard", "droid_variants", "kt_soft"),
    "encoders": ("kt_linear", "droid_variants", "kt"),
    "film_axis_frame": ("axes_joint", "multi_embodiment", "mix_kt_mix_film"),
    "env_state_input": ("token", "multi_embodiment", "mix_baseline"),
}


@pytest.mark.parametrize("name", BORROWED_BUDGETS)
def test_an_ablation_takes_its_headline_studys_budget_and_one_of_its_rows_is_that_studys_row(name):
    own_row, headline, row = BORROWED_BUDGETS[name]
    ablation, source = STUDIES[name], STUDIES[headline]
    assert (ablation.budget.demos, ablation.budget.train_steps, ablation.budget.trials) == (
        source.budget.demos,
        source.budget.train_steps,
        source.budget.trials,
    )
    assert ablation.budget.calibrated and ablation.budget.curve_steps() == (source.budget.train_steps,)
    assert headline in ablation.budget.note and source.condition(row).label in ablation.budget.note
    mine = next(job for job in _jobs(ablation) if job.condition.name == own_row)
    theirs = next(job for job in _jobs(source) if job.condition.name == row)
    assert mine.config.model == theirs.config.model and mine.config.datasets == theirs.config.datasets


@pytest.mark.parametrize("name", ["droid_variants_apft", "multi_embodiment_apft", "g1_variants_base"])
def test_the_paper_protocol_fine_tunes_every_row_from_the_base_on_the_seeds_own_subset(name):
    from morphformer.study.runner import base_run_dir

    study = STUDIES[name]
    assert study.base == "sim_base" and study.budget.subset == 0.125
    jobs = plan(study, RunOptions(out=Path("results"), work=Path("runs/x"), seeds=2, trials=10))
    for job in jobs:
        c = job.config
        assert c.init_weights == str(base_run_dir(study, job.condition, job.seed, Path("runs/x")))
        assert c.init_weights == "runs/sim_base/base/seed_0"
        assert {(d.episode_fraction, d.episode_seed) for d in c.datasets} == {(0.125, job.seed)}
        assert c.finetune == ("full" if name == "g1_variants_base" else "apft")
        m = c.model.morphology
        if m.kinematic_tokens:  # the paper's encoder, the zero-init gate, Soft-Mask from zero
            assert m.encoder == "lin_swiglu_lin" and m.kt_gate and "lin_swiglu_lin" in job.condition.label
            assert m.topology_init == "zero"
            assert m.kt_attend_actions is not job.condition.name.endswith("_blind")
        assert job.made_with()["train"]["init_weights"] == "study sim_base"


def test_the_base_trains_on_no_studys_tasks_and_its_tokenizer_covers_every_sim_prompt():
    from morphformer.sim.tasks import TASKS
    from morphformer.train.presets import get_config

    base = get_config("sim_base")
    base_tasks = {(d.embodiment, d.repo_id) for d in base.datasets}
    assert {e for e, _ in base_tasks} == {"panda", "so101", "g1_dex1"} and len(base_tasks) == 12
    for study in STUDIES.values():
        if study.name not in BASES:
            assert not base_tasks & {(d.embodiment, d.repo_id) for j in _jobs(study) for d in j.config.datasets}
    assert set(base.prompts) == {t.instruction for t in TASKS.values()}


def test_a_subset_keeps_at_least_one_demonstration():
    with pytest.raises(StudyError, match="subset"):
        Budget(demos=4, train_steps=10, trials=1, subset=0.1)
    with pytest.raises(StudyError, match="subset"):
        Budget(demos=4, train_steps=10, trials=1, subset=1.5)


def test_the_low_data_so101_gets_the_same_seeded_demos_alone_and_in_the_mixture():
    from morphformer.data.dataset import select_episodes

    jobs = plan(STUDIES["so101_low_data"], RunOptions(out=Path("results"), work=Path("runs/x"), seeds=2, trials=10))
    draws = {}
    for job in jobs:
        (so101,) = [d for d in job.config.datasets if d.embodiment == "so101"]
        others = [d for d in job.config.datasets if d.embodiment != "so101"]
        assert all(d.episode_fraction == 1.0 for d in others)
        demos = int(job.condition.name.rsplit("_", 1)[1])
        draw = tuple(select_episodes(200, so101.episode_fraction, so101.episode_seed))
        assert len(draw) == demos
        draws.setdefault((demos, job.seed), set()).add(draw)
    assert all(len(d) == 1 for d in draws.values())  # mixture and alone, both variants: one draw
    assert draws[(10, 0)] != draws[(10, 1)]
