"""Lesions (study/lesions.py): each changes what it should and nothing else, the policy is intact
again after each, and `study lesions --checkpoint` writes one row per applicable lesion.

The equivalences run on the checkpoint's own batches through models of its size with every weight
randomised (trained weights' stand-in: at init the morphology modules are zero and no lesion
would change anything); a lesioned model is compared with a model built without the module,
holding the same weights."""

import dataclasses
import json
import shutil

import pytest
import torch

from morphformer.cli import main
from morphformer.errors import ConfigError
from morphformer.evaluate.rollout import TaskResult, TrialResult
from morphformer.model import Pi05Policy
from morphformer.model.configuration import MORPHOLOGY_VARIANTS, MorphologyConfig, get_config
from morphformer.policy import load_policy
from morphformer.study import lesions, results
from morphformer.study.definitions import Budget, Condition, Evaluation, Study
from morphformer.study.report import write_report

KT_MIX_FILM = MORPHOLOGY_VARIANTS["kt_mix_film"]
GATED_KT_FILM = dataclasses.replace(MORPHOLOGY_VARIANTS["kt_film"], kt_gate=True)  # no mask: two lesions skip


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    from morphformer.testing.checkpoints import random_checkpoint

    model = get_config("tiny").replace(morphology=GATED_KT_FILM)
    root = tmp_path_factory.mktemp("lesions")
    return random_checkpoint(root, tasks=("put the cube in the bowl",), frames=20, steps=2, model=model)


@pytest.fixture(scope="module")
def batch(checkpoint):
    """One fixed loss batch of the checkpoint's training data: (batch, noise, time)."""
    policy = load_policy(checkpoint)
    (first,) = lesions.loss_batches(checkpoint, policy.transform, lesions.LesionOptions(batches=1, batch_size=2))
    return policy.model.config, first


def randomised(batch, morphology: MorphologyConfig) -> Pi05Policy:
    config, _ = batch
    torch.manual_seed(0)
    model = Pi05Policy(config.replace(morphology=morphology))
    with torch.no_grad():
        for param in model.parameters():
            param.normal_(0.0, 0.2)
    return model.eval()


def built_without(model: Pi05Policy, morphology: MorphologyConfig) -> Pi05Policy:
    """A model built with `morphology`, holding `model`'s weights (the modules it lacks are left out)."""
    other = Pi05Policy(model.config.replace(morphology=morphology))
    missing, _ = other.load_state_dict(model.state_dict(), strict=False)
    assert not missing
    return other.eval()


def velocity(model: Pi05Policy, batch, emb=None) -> torch.Tensor:
    _, (data, noise, time) = batch
    t = time[:, None, None]
    with torch.no_grad():
        return model.forward_velocity(data.obs, t * noise + (1 - t) * data.actions, time, emb or data.emb)


def assert_lesion_equals(model, name, reference, batch):
    intact = velocity(model, batch)
    with lesions.lesioned(model, name):
        lesioned = velocity(model, batch)
    assert torch.allclose(lesioned, velocity(reference, batch), atol=1e-5, rtol=0)
    assert not torch.allclose(lesioned, intact, atol=1e-3), f"{name} changed nothing"


@pytest.mark.parametrize("kt_gate", [False, True], ids=["one_softmax", "gated"])
def test_kt_dropped_equals_the_model_without_kinematic_tokens(batch, kt_gate):
    model = randomised(batch, dataclasses.replace(KT_MIX_FILM, kt_gate=kt_gate))
    assert_lesion_equals(model, "kt_dropped", built_without(model, MorphologyConfig()), batch)


def test_film_zeroed_equals_the_model_without_film(batch):
    model = randomised(batch, KT_MIX_FILM)
    assert_lesion_equals(model, "film_zeroed", built_without(model, MORPHOLOGY_VARIANTS["kt_mix"]), batch)


@pytest.mark.parametrize(
    ("variant", "lesion", "topology"), [("kt_soft", "mask_removed", "none"), ("kt_mix", "mask_full", "full")]
)
def test_a_mask_lesion_equals_the_model_built_with_that_topology(batch, variant, lesion, topology):
    model = randomised(batch, MORPHOLOGY_VARIANTS[variant])
    reference = MorphologyConfig(kinematic_tokens=True, topology=topology)
    assert_lesion_equals(model, lesion, built_without(model, reference), batch)


def test_descriptors_shuffled_equals_feeding_each_robot_a_fixed_derangement(batch):
    model = randomised(batch, KT_MIX_FILM)
    _, (data, _, _) = batch
    num_joints = int(data.emb.joint_mask[0].sum())
    perm = lesions.derangement(num_joints, data.emb.names[0], seed=0)
    assert sorted(perm) == list(range(num_joints)) and all(perm != range(num_joints))
    assert (perm == lesions.derangement(num_joints, data.emb.names[0], seed=0)).all()  # fixed
    descriptors = data.emb.descriptors.clone()
    descriptors[:, :num_joints] = data.emb.descriptors[:, torch.as_tensor(perm)]
    permuted = dataclasses.replace(data.emb, descriptors=descriptors)
    with lesions.lesioned(model, "descriptors_shuffled"):
        lesioned = velocity(model, batch)
    assert torch.allclose(lesioned, velocity(model, batch, permuted), atol=1e-6, rtol=0)
    assert not torch.allclose(lesioned, velocity(model, batch), atol=1e-3)


def test_the_model_is_intact_after_every_lesion_also_after_an_error(batch):
    model = randomised(batch, dataclasses.replace(KT_MIX_FILM, kt_gate=True))
    intact, weights, config = (
        velocity(model, batch),
        {k: v.clone() for k, v in model.state_dict().items()},
        model.config,
    )
    for name in lesions.LESIONS:
        with pytest.raises(RuntimeError), lesions.lesioned(model, name):
            raise RuntimeError("inside the lesion")
        with lesions.lesioned(model, name):
            pass
        assert model.config == config and model.morphology.config == config.morphology, name
        assert all(torch.equal(v, weights[k]) for k, v in model.state_dict().items()), name
    # every lesion changes the velocity (the tests above), so one left behind would show here
    assert torch.equal(velocity(model, batch), intact)


def test_a_lesion_that_does_not_apply_is_named_and_refused(batch):
    model = randomised(batch, MORPHOLOGY_VARIANTS["kt"])
    assert lesions.skip_reason(model, "film_zeroed") == "no FiLM"
    assert lesions.skip_reason(model, "mask_removed") == "no mask (topology none)"
    assert lesions.skip_reason(randomised(batch, MORPHOLOGY_VARIANTS["kt_full"]), "mask_full") is not None
    with pytest.raises(ConfigError, match="does not apply"), lesions.lesioned(model, "film_zeroed"):
        pass


@pytest.fixture(scope="module")
def measured(checkpoint, tmp_path_factory):
    """`study lesions --checkpoint` of the tiny checkpoint: its lesions.json."""
    out = tmp_path_factory.mktemp("measured") / "lesions"
    argv = ["study", "lesions", "--checkpoint", str(checkpoint.parent.parent), "--task", "cube_in_bowl"]
    argv += ["--trials", "1", "--max-steps", "4", "--batches", "1", "--batch-size", "2", "--out", str(out)]
    assert main(argv) == 0
    return out / lesions.JSON_FILE


def test_study_lesions_of_a_checkpoint_writes_one_row_per_applicable_lesion(checkpoint, measured):
    out = measured.parent
    result = json.loads((out / lesions.JSON_FILE).read_text())
    assert [row["lesion"] for row in result["lesions"]] == ["kt_dropped", "film_zeroed", "descriptors_shuffled"]
    assert {s["lesion"]: s["reason"] for s in result["skipped"]} == {
        "mask_removed": "no mask (topology none)",
        "mask_full": "no mask (topology none)",
    }
    assert result["intact"]["trials"] == 1 and result["checkpoint"] == str(checkpoint)
    for row in result["lesions"]:
        assert row["trials"] == 1 and row["loss_ratio"] > 0 and 0 <= row["p_mcnemar"] <= 1
        assert list(row["tasks"]) == ["panda/cube_in_bowl"]
    table = (out / lesions.MARKDOWN_FILE).read_text()
    assert "| intact | 1.00 |" in table and "| kinematic tokens dropped |" in table
    assert "Skipped: mask removed (no mask (topology none))" in table


def test_study_lesions_takes_a_study_or_a_checkpoint_not_both(checkpoint, capsys):
    assert main(["study", "lesions", "droid_variants", "--checkpoint", str(checkpoint)]) == 2
    assert "NAME or --checkpoint" in capsys.readouterr().err
    assert main(["study", "lesions", "droid_variants", "--max-steps", "4"]) == 2
    assert "--max-steps: --checkpoint's options" in capsys.readouterr().err


STUDY = Study(
    name="lesion_smoke",
    title="a tiny study",
    conditions=(
        Condition("baseline", "sim_panda/baseline", "pi0.5", train_tasks=("cube_in_bowl",)),
        Condition("kt_film", "sim_panda/kt_film", "KT + FiLM", train_tasks=("cube_in_bowl",)),
    ),
    budget=Budget(demos=1, train_steps=2, trials=1, calibrated=True),
    evaluation=Evaluation(num_envs=1, max_steps=4),
)


def test_study_lesions_lesion_each_morphology_condition_and_the_report_shows_them(
    checkpoint, measured, tmp_path, monkeypatch
):
    out, work = tmp_path / "results", tmp_path / "work"
    shutil.copytree(checkpoint.parent.parent, work / "kt_film" / "seed_0")  # stands in for its trained run
    calls = []

    def measure(step_dir, tasks, options, log):  # the measurement is under test above
        calls.append((step_dir, tasks, options.evaluation))
        return {**lesions.read(measured), "settings": options.settings()}

    monkeypatch.setattr(lesions, "measure", measure)
    options = lesions.LesionOptions(trials=1, batches=1, batch_size=2)
    logged = []
    (path,) = lesions.run_study_lesions(STUDY, out, work, 1, (), options, logged.append)
    assert path == results.seed_dir(out, "kt_film", 0) / lesions.JSON_FILE
    assert calls == [
        (
            work / "kt_film" / "seed_0" / checkpoint.parent.name / checkpoint.name,
            (("panda", "cube_in_bowl"),),
            STUDY.evaluation,
        )
    ]
    assert "baseline seed 0: no morphology modules, nothing to lesion" in logged
    logged.clear()
    assert lesions.run_study_lesions(STUDY, out, work, 1, (), options, logged.append) == [path]
    assert logged == [
        "baseline seed 0: no morphology modules, nothing to lesion",
        f"kt_film seed 0: {path} is there already",
    ]
    logged.clear()  # a run not trained to the end is skipped, with a line; the others are lesioned
    assert lesions.run_study_lesions(STUDY, out, work, 2, (), options, logged.append) == [path]
    final = work / "kt_film" / "seed_1" / checkpoint.parent.name / checkpoint.name
    assert f"kt_film seed 1: not trained to the end yet (no {final}), skipped" in logged

    outcome = TaskResult("panda", "cube_in_bowl", (TrialResult(0, True, 1.0, 3),), 8)
    header = {"study": STUDY.name, "condition": "kt_film", "seed": 0, "trials": 1, "curve_trials": None}
    results.write_summary(path.with_name(results.SUMMARY_FILE), header, [(2, {("panda", "cube_in_bowl"): outcome})])
    text = write_report(STUDY, out).read_text()
    assert "## Lesions" in text and "### KT + FiLM, seed 0 (step 2)" in text
    assert "| FiLM zeroed |" in text and "Skipped: mask removed" in text
