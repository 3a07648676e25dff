"""`morphformer study list | run | report` through the CLI: listings, refusals and bad input as one
`error:` line with exit status 2."""

import json
from dataclasses import replace

from morphformer.cli import main
from morphformer.study.definitions import PLACEHOLDER, STUDIES


def test_list_shows_every_study_with_its_conditions_and_estimated_hours(capsys):
    assert main(["study", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:6] == ["study", "conditions", "seeds", "runs", "budget", "est."]
    rows = {line.split()[0]: line.split() for line in lines[1 : 1 + len(STUDIES)]}
    assert list(rows) == list(STUDIES)
    for name, cells in rows.items():
        assert (
            int(cells[1]) == len(STUDIES[name].conditions)
            and int(cells[3]) == len(STUDIES[name].conditions) * STUDIES[name].seeds
        )
        assert cells[4] == ("calibrated" if STUDIES[name].budget.calibrated else "uncalibrated") and float(cells[5]) > 0


def test_an_uncalibrated_study_is_refused_unless_allowed(tmp_path, capsys, monkeypatch):
    out = tmp_path / "results"
    name = "chunks_placeholder"  # a new study starts at the placeholder budget
    monkeypatch.setitem(STUDIES, name, replace(STUDIES["chunks"], name=name, budget=PLACEHOLDER))
    assert main(["study", "run", name, "--out", str(out), "--work", str(tmp_path / "work")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: study {name}: its budget is not calibrated yet") and "--allow-uncalibrated" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists() and not (tmp_path / "work").exists()


def test_unknown_studies_and_bad_counts_are_one_error_line(capsys):
    assert main(["study", "run", "droid"]) == 2
    assert "unknown study 'droid'" in capsys.readouterr().err
    assert main(["study", "run", "droid_variants", "--seeds", "0", "--allow-uncalibrated"]) == 2
    assert "--seeds must be >= 1, got 0" in capsys.readouterr().err
    assert main(["study"]) == 2
    assert capsys.readouterr().err.startswith("error: the following arguments are required")


def test_lesions_of_a_study_not_trained_yet_is_one_error_line(tmp_path, capsys):
    command = ["study", "lesions", "droid_variants_apft", "--work", str(tmp_path / "work"), "--out", str(tmp_path)]
    assert main(command) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: no final checkpoint under {tmp_path / 'work'} for kt seed 0, kt_full seed 0, ")
    assert err.endswith("; `morphformer study run droid_variants_apft` trains them\n") and err.count("\n") == 1


def test_report_of_a_corrupt_summary_is_one_error_line(tmp_path, capsys):
    path = tmp_path / "kt" / "seed_0" / "summary.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"curve": []}))
    assert main(["study", "report", "droid_variants", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and "not a study summary" in err
