"""`morphformer report EVAL_DIR ...`: one paper-style table from several `morphformer eval` folders.

Each folder is one row (a variant trained and evaluated on its own, as the paper's Table 3 rows
are); its label is the variant its checkpoint was trained as, or `--label`. The quickstart's
`trials/<variant>/` folders work too. Writes `table.md`
(the SR table, then the progress table), `table.tex` and `sr_bar.png` under `--out`, and prints
the Markdown.
"""

from __future__ import annotations

import argparse
import json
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


def run(args: argparse.Namespace) -> int:
    from morphformer.evaluate.report import bar_chart, latex_table, report_markdown, success_rates

    if args.label is not None and len(args.label) != len(args.eval_dirs):
        raise ConfigError(
            f"got {len(args.label)} --label for {len(args.eval_dirs)} folders; give one per folder, in order"
        )
    rows: dict[str, dict[Condition, TaskResult]] = {}
    for i, directory in enumerate(args.eval_dirs):
        variant, results = load_eval_dir(directory)
        label = args.label[i] if args.label else variant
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
    print(markdown, end="")
    print(f"table.md, table.tex and sr_bar.png in {args.out}")
    if args.json:
        print(
            json.dumps(
                {label: {f"{e}/{t}": r.summary() for (e, t), r in results.items()} for label, results in rows.items()}
            )
        )
    return 0
