"""`morphformer quickstart --smoke`: the main job end to end (collect, train, evaluate, report)."""

import json

import pytest
from train_helpers import write_config

from morphformer.cli import main

pytestmark = pytest.mark.slow


def test_smoke_quickstart_writes_the_report_and_a_json_last_line(tmp_path, capsys):
    out = tmp_path / "quickstart"
    assert main(["quickstart", "--smoke", "--out", str(out), "--json"]) == 0
    stdout = capsys.readouterr().out.strip().splitlines()
    assert "about" in stdout[0] and "min in total" in stdout[0]  # the estimate comes first
    result = json.loads(stdout[-1])
    assert result["report"] == str(out)
    assert set(result["macro_sr"]) == {"baseline", "kt_mix_film"} and all(
        0 <= m <= 1 for m in result["macro_sr"].values()
    )
    assert set(result["variants"]) == {"baseline", "kt_mix_film"}
    for tasks in result["variants"].values():
        assert set(tasks) == {"panda/cube_in_bowl", "panda/can_in_mug", "panda/banana_in_bin", "so101/orange_on_plate"}
        for stats in tasks.values():
            assert stats["trials"] == 2 and 0 <= stats["ci_low"] <= stats["sr"] <= stats["ci_high"] <= 1
            progress = stats["progress"]
            assert (
                progress["lifted"]["trials"] == 2
                and 0 <= progress["median_closest_approach_m"] <= progress["median_start_distance_m"]
            )
    sr_table, progress = (out / "table.md").read_text().split("\n\n", 1)
    sr_table = sr_table.splitlines()
    assert sr_table[0].startswith("| Variant | Avg | Macro | panda/cube_in_bowl")
    assert [row.split(" | ")[0] for row in sr_table[2:]] == ["| pi0.5", "| KT + Mix-Mask + FiLM"]
    assert "Lifted" in progress and progress.count(" cm |") == 2 * 4  # a row per variant, a cell per task
    assert (out / "table.tex").read_text().count(r"\pm") == 2 * 5  # Avg + 4 tasks per row
    for name in ("sr_bar.png", "learning_curves.png", "lift_curves.png", "summary.json", "logs/quickstart.log"):
        assert (out / name).stat().st_size > 0, name
    for variant in ("baseline", "kt_mix_film"):
        assert (out / "trials" / variant / "trials_so101_orange_on_plate.csv").is_file()
        assert list((out / "checkpoints" / variant / "checkpoints").glob("step_*/model.safetensors"))
        assert list((out / "videos" / variant).glob("*.gif"))
    curves = json.loads((out / "summary.json").read_text())["learning_curves"]
    assert [point["step"] for point in curves["kt_mix_film"]] == [3, 6]
    assert all(0 <= share <= 1 for point in curves["baseline"] for share in point["lifted"].values())


def test_side_by_side_training_reports_the_last_logged_step(tmp_path):
    import json
    from types import SimpleNamespace

    from morphformer import quickstart

    config = SimpleNamespace(run_dir=tmp_path, steps=600)
    assert quickstart._progress("baseline", config) == "baseline starting"
    (tmp_path / "metrics.jsonl").write_text(
        json.dumps({"step": 30, "loss": 0.9}) + "\n" + json.dumps({"step": 60, "loss": 0.4567}) + "\n"
    )
    assert quickstart._progress("baseline", config) == "baseline 60/600 (loss 0.457)"


def test_a_finished_report_is_replaced_only_with_overwrite(tmp_path, capsys):
    (tmp_path / "summary.json").write_text("{}")
    (tmp_path / "checkpoints" / "baseline").mkdir(parents=True)
    (tmp_path / "data").mkdir()
    assert main(["quickstart", "--smoke", "--out", str(tmp_path)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (tmp_path / "summary.json").is_file() and (tmp_path / "checkpoints" / "baseline").is_dir()  # untouched

    from morphformer import quickstart

    quickstart._check_output(tmp_path, overwrite=True)
    assert not (tmp_path / "summary.json").exists() and not (tmp_path / "checkpoints").exists()
    assert (tmp_path / "data").is_dir()  # collected data is kept for reuse


def test_smoke_runs_write_to_their_own_default_folder():
    from morphformer import quickstart

    assert quickstart.DEFAULT_OUT["smoke"] != quickstart.DEFAULT_OUT["full"]


# The quickstart's side-by-side trainings under morphformer's SIGTERM handler, in a process of their own.
_SIDE_BY_SIDE = """
import signal, sys
from morphformer import quickstart
from morphformer.cli import _raise_terminated
from morphformer.errors import TrainingStopped
from morphformer.train.presets import load_config

signal.signal(signal.SIGTERM, _raise_terminated)
config = load_config(sys.argv[1])
try:
    quickstart._train_all({v: config.replace(output_dir=f"{sys.argv[2]}/{v}") for v in ("a", "b")}, 2, print)
except TrainingStopped as stopped:
    print(f"stopped: {stopped}", file=sys.stderr)
    sys.exit(128 + stopped.signal_number)
"""


def test_sigterm_of_the_quickstart_alone_stops_its_side_by_side_trainings_with_a_checkpoint(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from morphformer.embodiment import load_embodiment
    from morphformer.testing.random_dataset import write_random_dataset
    from morphformer.train.checkpoint import STEP_PREFIX, list_checkpoints

    data = write_random_dataset(tmp_path / "panda", load_embodiment("panda").joint_names, episodes=2, frames=12)
    # far more steps than it can take before it is stopped
    config = write_config(tmp_path / "config.yaml", {"panda": data}, steps=100_000, save_interval=100_000)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    command = [sys.executable, "-c", _SIDE_BY_SIDE, str(config), str(tmp_path / "runs")]
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    metrics = [tmp_path / "runs" / v / "metrics.jsonl" for v in ("a", "b")]
    deadline = time.monotonic() + 180
    while not all(m.is_file() and m.read_text() for m in metrics) and time.monotonic() < deadline:
        assert process.poll() is None, "the trainings ended before they were stopped: " + process.stderr.read()[-500:]
        time.sleep(0.2)
    process.send_signal(signal.SIGTERM)  # to the quickstart's process only, as `kill PID` does
    assert process.wait(timeout=120) == 128 + signal.SIGTERM
    message = process.stderr.read().strip().splitlines()[-1]
    assert message.startswith("stopped: SIGTERM during training: a at step "), message
    for variant in ("a", "b"):
        saved = list_checkpoints(tmp_path / "runs" / variant)
        assert saved, f"{variant} saved no checkpoint"
        step = int(saved[-1].name.removeprefix(STEP_PREFIX))
        assert 0 < step < 100_000 and f"{variant} at step {step} of 100000: saved {saved[-1]}" in message
