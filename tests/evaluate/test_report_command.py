"""`morphformer report`: several eval folders -> one paper-style table."""

import json

import pytest

from morphformer.cli import main
from morphformer.evaluate.rollout import TaskResult, TrialResult

TASKS = (("panda", "cube_in_bowl"), ("so101", "orange_on_plate"))


def _eval_dir(path, successes: int, variant: str | None, checkpoint: str = "runs/x/checkpoints/step_00001000"):
    """A folder as `morphformer eval` writes it (summary.json naming the variant and checkpoint), or
    as the quickstart's trials/<variant>/ (trial files only) when variant is None."""
    results = []
    for embodiment, task in TASKS:
        trials = tuple(
            TrialResult(i, i < successes, 1.0 if i < successes else None, 50, 0.05 * (i % 2), 0.1, 0.2)
            for i in range(10)
        )
        results.append(TaskResult(embodiment, task, trials, replan_steps=8))
        results[-1].save(path)
    if variant is not None:
        summary = {"variant": variant, "checkpoint": checkpoint, "tasks": [r.summary() for r in results]}
        (path / "summary.json").write_text(json.dumps(summary))
    return path


def test_rows_come_from_the_folders_labelled_by_variant(tmp_path, capsys):
    base = _eval_dir(tmp_path / "baseline", successes=2, variant=None)  # quickstart layout: named by its folder
    ours = _eval_dir(tmp_path / "run2_eval", successes=5, variant="kt_mix_film")
    assert main(["report", str(base), str(ours), "--out", str(tmp_path / "out"), "--json"]) == 0
    stdout = capsys.readouterr().out.strip().splitlines()
    table = (tmp_path / "out" / "table.md").read_text().splitlines()
    assert table[0] == "| Variant | Avg | Macro | panda/cube_in_bowl | so101/orange_on_plate |"
    assert table[2].startswith("| pi0.5 | 20.0 ± ") and table[3].startswith("| KT + Mix-Mask + FiLM | **50.0** ± ")
    assert "50 ± " in table[-1]  # progress: 5 of 10 trials lifted 5 cm
    assert (tmp_path / "out" / "sr_bar.png").stat().st_size > 0 and r"\pm" in (
        tmp_path / "out" / "table.tex"
    ).read_text()
    rows = json.loads(stdout[-1])
    assert rows["kt_mix_film"]["panda/cube_in_bowl"]["successes"] == 5


def test_labels_override_and_must_match_the_folders(tmp_path, capsys):
    a, b = _eval_dir(tmp_path / "a", 1, "baseline"), _eval_dir(tmp_path / "b", 3, "baseline")
    assert main(["report", str(a), str(b), "--out", str(tmp_path / "out")]) == 2
    assert "--label" in capsys.readouterr().err  # two rows called baseline
    assert main(["report", str(a), str(b), "--label", "seed 0", "--out", str(tmp_path / "out")]) == 2
    assert (
        main(["report", str(a), str(b), "--label", "seed 0", "--label", "seed 1", "--out", str(tmp_path / "out")]) == 0
    )
    assert "| seed 1 |" in (tmp_path / "out" / "table.md").read_text()


@pytest.mark.parametrize("damage", ["missing", "empty", "corrupt"])
def test_a_folder_without_eval_results_is_one_line_exit_2(tmp_path, capsys, damage):
    folder = tmp_path / "eval"
    if damage != "missing":
        folder.mkdir()
    if damage == "corrupt":
        _eval_dir(folder, 1, "baseline")
        (folder / "trials_so101_orange_on_plate.json").write_text("{not json")
    assert main(["report", str(folder), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and str(folder) in err[0]
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_curves_join_one_runs_checkpoints_and_table_its_latest_step(tmp_path, capsys):
    def step(run, variant, n, successes):
        checkpoint = f"runs/{run}/checkpoints/step_{n:08d}"
        return str(_eval_dir(tmp_path / f"{run}_{n}", successes, variant, checkpoint))

    folders = [step("b", "baseline", 2000, 6), step("b", "baseline", 1000, 1), step("k", "kt_mix_film", 1000, 3)]
    out = tmp_path / "out"
    assert main(["report", *folders, "--curves", "--out", str(out), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rows["baseline"]["panda/cube_in_bowl"]["successes"] == 6  # step 2000, the latest, not the last given
    assert rows["kt_mix_film"]["panda/cube_in_bowl"]["successes"] == 3
    assert (out / "learning_curves.png").stat().st_size > 0

    again = step("b2", "baseline", 1000, 2)  # a second folder of baseline at step 1000
    assert main(["report", *folders, again, "--curves", "--out", str(tmp_path / "o2")]) == 2
    assert "step 1000" in capsys.readouterr().err and not (tmp_path / "o2").exists()
    quickstart_layout = str(_eval_dir(tmp_path / "trials", 1, None))
    assert main(["report", quickstart_layout, "--curves", "--out", str(tmp_path / "o3")]) == 2
    assert "summary.json" in capsys.readouterr().err
