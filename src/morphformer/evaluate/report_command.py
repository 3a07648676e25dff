"""`morphformer report EVAL_DIR ...`: one paper-style table from several `morphformer eval` folders.

Each folder is one row (a variant trained and evaluated on its own, as the paper's Table 3 rows
are); its label is the variant its checkpoint was trained as, or `--label`. The quickstart's
`trials/<variant>/` folders work too. Writes `table.md`
(the SR table, then the progress table), `table.tex` and `sr_bar.png` under `--out`, and prints
the Markdown.

`--curves`: the folders are checkpoints of runs at several training steps (the step is read from
the checkpoint path eval's summary.json names, `.../step_00006000`). Folders with one label form
one run's learning curve (`learning_curves.png`: SR vs step), and the table has one row per run,
its latest step.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from morphformer.errors import ConfigError
from morphformer.evaluate.rollout import Condition, TaskResult

SUMMARY_FILE = "summary.json"  # what `morphformer eval` writes beside its per-trial files


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "eval_dirs", type=Path, nargs="+", help="folders `morphformer eval` wrote (its --out), one row each"
    )
    parser.add_argument(
        "--label",
        action="append",
        default=None,
        help="row label of each folder, in order (default: the variant of its checkpoint)",
    )
    parser.add_argument("--out", type=Path, required=True, help="folder for table.md, table.tex and sr_bar.png")
    parser.add_argument(
        "--json", action="store_true", help="print the rows' per-task SR and intervals as one JSON object, last line"
    )
    parser.add_argument(
        "--curves",
        action="store_true",
        help="folders with one label are one run's checkpoints: also learning_curves.png (SR vs step); "
        "the table shows each run's latest step",
    )


def load_eval_dir(directory: Path) -> tuple[str, dict[Condition, TaskResult]]:
    """An eval folder -> (its row label, per-task results).

    With eval's summary.json: its checkpoint's variant and its task order. Without one (the
    quickstart's `trials/<variant>/`): the folder's name and its trial files in name order.
    """
    summary_path = directory / SUMMARY_FILE
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
            files = [directory / f"trials_{t['embodiment']}_{t['task']}.json" for t in summary["tasks"]]
            label = summary.get("variant", directory.name)
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise ConfigError(f"{summary_path}: not the summary `morphformer eval` writes ({err})") from err
    else:
        files, label = sorted(directory.glob("trials_*.json")), directory.name
    if not files:
        raise ConfigError(
            f"{directory}: no `morphformer eval` results here (no {SUMMARY_FILE}, no trials_*.json); pass the folder eval wrote"
        )
    results = [TaskResult.load(path) for path in files]
    return label, {(r.embodiment, r.task): r for r in results}


def checkpoint_step(directory: Path) -> int:
    """The training step of the checkpoint an eval folder scored (from its summary.json)."""
    try:
        checkpoint = str(json.loads((directory / SUMMARY_FILE).read_text())["checkpoint"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ConfigError(
            f"{directory}: --curves reads the checkpoint's step from the summary.json `morphformer eval` writes ({err})"
        ) from err
    found = re.search(r"step_(\d+)", checkpoint)
    if found is None:
        raise ConfigError(
            f"{directory}: its checkpoint {checkpoint} names no step_N folder, so --curves cannot place it"
        )
    return int(found.group(1))


def learning_curve_points(
    labelled: list[tuple[str, Path, dict[Condition, TaskResult]]],
) -> dict[str, list[tuple[int, dict[Condition, TaskResult]]]]:
    """(label, folder, results) -> per label its (step, results), by step; one folder per label and step."""
    curves: dict[str, dict[int, dict[Condition, TaskResult]]] = {}
    for label, directory, results in labelled:
        step = checkpoint_step(directory)
        points = curves.setdefault(label, {})
        if step in points:
            raise ConfigError(
                f"two folders of {label!r} scored step {step} ({directory} and an earlier one); "
                "give each run its own --label"
            )
        points[step] = results
    return {label: sorted(points.items()) for label, points in curves.items()}


def run(args: argparse.Namespace) -> int:
    from morphformer.evaluate.report import bar_chart, latex_table, learning_curves, report_markdown, success_rates

    if args.label is not None and len(args.label) != len(args.eval_dirs):
        raise ConfigError(
            f"got {len(args.label)} --label for {len(args.eval_dirs)} folders; give one per folder, in order"
        )
    labelled = []
    for i, directory in enumerate(args.eval_dirs):
        variant, results = load_eval_dir(directory)
        labelled.append((args.label[i] if args.label else variant, directory, results))
    curves: dict[str, list[tuple[int, dict[Condition, TaskResult]]]] = {}
    rows: dict[str, dict[Condition, TaskResult]] = {}
    if args.curves:
        curves = learning_curve_points(labelled)
        rows = {label: points[-1][1] for label, points in curves.items()}  # each run's latest step
    else:
        for label, directory, results in labelled:
            if label in rows:
                raise ConfigError(
                    f"two folders are labelled {label!r} ({directory} and an earlier one); name the rows with --label"
                )
            rows[label] = results
    table = success_rates(rows)
    markdown = report_markdown(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(markdown)
    (args.out / "table.tex").write_text(latex_table(table))
    bar_chart(table, args.out / "sr_bar.png")
    written = "table.md, table.tex and sr_bar.png"
    if curves:
        curve_rates = {
            label: [(step, {c: r.rate for c, r in results.items()}) for step, results in points]
            for label, points in curves.items()
        }
        learning_curves(curve_rates, args.out / "learning_curves.png")
        written = "table.md, table.tex, sr_bar.png and learning_curves.png"
    print(markdown, end="")
    print(f"{written} in {args.out}")
    if args.json:
        print(
            json.dumps(
                {label: {f"{e}/{t}": r.summary() for (e, t), r in results.items()} for label, results in rows.items()}
            )
        )
    return 0
