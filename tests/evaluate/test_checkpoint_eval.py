"""`morphformer eval` and the periodic-eval hook on a real (tiny, 2-step) checkpoint."""

import json

import pytest

from morphformer.cli import main
from morphformer.evaluate.periodic import eval_hook, read_curve
from morphformer.evaluate.rollout import RolloutConfig


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    from morphformer.testing.checkpoints import random_checkpoint

    return random_checkpoint(tmp_path_factory.mktemp("ckpt"), tasks=("put the cube in the bowl",), frames=20, steps=2)


def test_eval_reports_sr_with_wilson_ci_and_writes_per_trial_files(checkpoint, tmp_path, capsys):
    out = tmp_path / "eval"
    argv = [
        "eval",
        "--checkpoint",
        str(checkpoint.parent.parent),
        "--task",
        "cube_in_bowl",
        "--trials",
        "3",
        "--num-envs",
        "3",
        "--max-steps",
        "8",
        "--videos",
        "1",
        "--out",
        str(out),
        "--json",
    ]
    assert main(argv) == 0
    stdout = capsys.readouterr().out.strip().splitlines()
    assert stdout[0].startswith("panda/cube_in_bowl: SR ") and "Wilson 95% CI" in stdout[0]
    summary = json.loads(stdout[-1])
    (task,) = summary["tasks"]
    assert (task["embodiment"], task["task"], task["trials"]) == ("panda", "cube_in_bowl", 3)
    assert task["ci_low"] <= task["sr"] <= task["ci_high"] and summary["macro_sr"] == task["sr"]
    assert summary["checkpoint"] == str(checkpoint)  # a run folder means its latest step
    assert summary["image_size"] == 32  # rendered at the tiny model's input resolution
    assert len((out / "trials_panda_cube_in_bowl.csv").read_text().splitlines()) == 4
    assert (out / "videos" / "panda_cube_in_bowl_seed0.gif").is_file()
    assert (out / "table.md").read_text().splitlines()[2].startswith("| KT + Mix-Mask + FiLM |")
    assert summary["variant"] == "kt_mix_film"
    assert main(["report", str(out), "--out", str(tmp_path / "report")]) == 0  # an eval folder is a report row
    assert (tmp_path / "report" / "table.md").read_text().splitlines()[2].startswith("| KT + Mix-Mask + FiLM |")


def test_eval_hook_appends_a_learning_curve_point_per_call(checkpoint, tmp_path):
    curve_path = tmp_path / "curve.jsonl"
    hook = eval_hook(
        [("panda", "cube_in_bowl")], RolloutConfig(trials=2, num_envs=2, max_steps=8, image_size=32), curve_path
    )
    hook(20, checkpoint)
    hook(10, checkpoint)
    curve = read_curve(curve_path)
    assert [step for step, _ in curve] == [10, 20]
    rate = curve[0][1][("panda", "cube_in_bowl")]
    assert rate.trials == 2 and rate.ci_low <= rate.sr <= rate.ci_high
