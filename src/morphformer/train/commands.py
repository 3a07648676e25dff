"""`morphformer train --config PRESET_OR_FILE [--field=value ...] [--resume] [--output DIR] [--episode-fraction F]`.

Every flag that is not one of this command's own overrides a config field, nested ones by dotted
path: `--steps=500 --model.morphology.topology=soft --datasets.0.root=data/panda` (`--key value`
and `key=value` work too). The same command runs on one CPU and under `accelerate launch
--num_processes N` (DDP).
"""

from __future__ import annotations

import argparse
import dataclasses
import os


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.allow_abbrev = False  # `--out=x` is no abbreviation of --output: it is a config field or an error
    parser.epilog = (
        "Any other --field=value overrides the config, nested fields by dotted path: --steps=500 "
        "--model.morphology.chunks=4 --datasets.0.root=data/panda (docs/design/config.md)."
    )
    parser.add_argument(
        "--config",
        help="a preset name (see --list), a .yaml/.json file, a run folder (its config.yaml) or a checkpoint folder",
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue from the latest checkpoint in the output folder"
    )
    parser.add_argument("--output", help="run folder (default runs/train/<preset>)")
    parser.add_argument(
        "--episode-fraction",
        type=float,
        metavar="F",
        help="train on a fixed seeded share F of every dataset's episodes (the paper's DROID 1/8: 0.125)",
    )
    parser.add_argument("--list", action="store_true", help="list the presets and exit")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (logs still go to metrics.jsonl)")


def parse_args(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """This command's flags; every other argument, wherever it stands, is a config override (in order)."""
    args, overrides = parser.parse_known_args(argv)
    args.overrides = overrides
    return args


def with_episode_fraction(config, fraction: float):
    """`config` with every dataset restricted to the same fixed seeded share of its episodes."""
    from morphformer.data.dataset import select_episodes

    select_episodes(1, fraction, 0)  # the range check, before anything is built
    return config.replace(datasets=tuple(dataclasses.replace(d, episode_fraction=fraction) for d in config.datasets))


def preset_table() -> list[str]:
    """`train --list`: one line per preset with what `train --config NAME` runs (its own steps), the
    presets the quickstart trains marked with the quickstart's shorter plan, and a closing note."""
    from morphformer import quickstart
    from morphformer.model.configuration import size_of
    from morphformer.train.presets import PRESETS

    plan = quickstart.FULL
    marked = {quickstart.PROTOCOL} | {f"{quickstart.PROTOCOL}/{v}" for v in quickstart.VARIANTS}
    width = max(map(len, PRESETS))
    lines = []
    for name, cfg in PRESETS.items():
        weights: dict[str, float] = {}
        for d in cfg.datasets:
            weights[d.embodiment] = weights.get(d.embodiment, 0.0) + d.weight
        data = ", ".join(f"{e}:{w:g}" for e, w in weights.items()) + f" ({len(cfg.datasets)} datasets)"
        mark = f"  [quickstart: {plan.train_steps} steps]" if name in marked else ""
        lines.append(
            f"{name:<{width}} {size_of(cfg.model) or 'custom':<6} {cfg.finetune:<5} bs {cfg.batch_size:<3} "
            f"{cfg.steps:>7} steps  {data}{mark}"
        )
    lines.append(
        "steps: what `morphformer train --config NAME` runs. [quickstart: N steps]: `morphformer quickstart` trains "
        f"that preset for N steps, on {plan.episodes} demonstrations per task; add `--steps=N` for a run of that length."
    )
    return lines


def run(args: argparse.Namespace) -> int:
    from morphformer.errors import ConfigError
    from morphformer.train.presets import load_config

    if args.list:
        print("\n".join(preset_table()))
        return 0
    if not args.config:
        raise ConfigError("--config is required: a preset name (`morphformer train --list`) or a config file")
    overrides = list(args.overrides) + ([f"--output_dir={args.output}"] if args.output else [])
    config = load_config(args.config, overrides)
    if args.episode_fraction is not None:
        config = with_episode_fraction(config, args.episode_fraction)

    from morphformer.train.trainer import train

    final = train(config, resume=args.resume, show_progress=not args.no_progress)
    if int(os.environ.get("RANK", "0")) == 0:  # under `accelerate launch`, one line, not one per process
        print(f"checkpoint: {final}")
    return 0
