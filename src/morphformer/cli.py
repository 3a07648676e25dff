"""`morphformer <command>`: one entry point; each command lives beside the code it drives.

Each command module defines `add_arguments(parser)` and `run(args) -> int` (and `parse_args(parser,
argv)` where it reads more than its flags: `train`'s config overrides). Only the module of
the command being run is imported, so `morphformer embodiment show` never pays for torch's import.
User errors (`MorphformerError`) become one line on stderr and exit status 2; so do argparse's
own errors (a missing or malformed flag) and a negative `--seed` of any command. SIGINT/SIGTERM
stop any command with one `stopped: ...` line and exit 128 + the signal's number, as a shell reports
a killed command: a training run saves a checkpoint first; elsewhere SIGTERM unwinds like Ctrl-C, so
staged output is removed and worker processes are shut down, not orphaned.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading

from morphformer.errors import MorphformerError, Terminated, TrainingStopped

# command -> (module, one-line help). Sub-commands (`embodiment show`) are the module's business.
COMMANDS: dict[str, tuple[str, str]] = {
    "embodiment": (
        "morphformer.embodiment.commands",
        "inspect a robot's kinematic graph and joint descriptors, or generate an arm",
    ),
    "model": ("morphformer.model.commands", "parameter counts and attention-mask pictures"),
    "sim": (
        "morphformer.sim.commands",
        "list simulated tasks, render their cameras, score the scripted expert, qualify an arm",
    ),
    "collect": ("morphformer.sim.collect", "record scripted-expert demonstrations as a LeRobotDataset"),
    "import": (
        "morphformer.data.importer",
        "one's own recordings (.npz per episode) as a LeRobotDataset bound to a URDF/MJCF",
    ),
    "check": ("morphformer.train.check", "check a training config's bindings against its datasets and robots"),
    "train": ("morphformer.train.commands", "train a policy from a preset or config file"),
    "pretrain-vision": (
        "morphformer.train.pretrain_vision",
        "pretrain the vision tower to find the objects in rendered sim layouts (the image track)",
    ),
    "eval": (
        "morphformer.evaluate.commands",
        "evaluate a checkpoint in a built-in task or any gymnasium env (success rate, Wilson CI)",
    ),
    "report": (
        "morphformer.evaluate.report_command",
        "one paper-style table (SR ± Δ, progress) from several eval folders",
    ),
    "quickstart": ("morphformer.quickstart", "collect, train, evaluate baseline vs morphology on CPU"),
    "study": (
        "morphformer.study.commands",
        "rerun a paper table (list, run, report, calibrate, lesions): resumable, with verdicts",
    ),
    "serve": ("morphformer.serve.commands", "serve a checkpoint over the openpi websocket protocol"),
}


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad flag is one `error: ...` line (no usage block), exit status 2.
    Sub-command parsers (`add_subparsers`) inherit the class."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"error: {message} (`{self.prog} --help` lists the options)\n")


def check_common(args: argparse.Namespace) -> None:
    """Rules every command shares: seeds are >= 0 (numpy's and the simulator's seeding refuse
    negative ones, deep inside a run)."""
    from morphformer.errors import ConfigError

    seed = getattr(args, "seed", None)
    if isinstance(seed, int) and seed < 0:
        raise ConfigError(f"--seed {seed}: seeds must be >= 0; give 0 or a positive integer")


def _raise_terminated(number, frame) -> None:
    raise Terminated


def _top_level_help() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: morphformer <command> [options]", "", "commands:"]
    lines += [f"  {name:<{width}}  {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "Run `morphformer <command> --help` for a command's options."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_top_level_help())
        return 0 if argv else 2
    if argv[0] == "--version":
        from morphformer import __version__

        print(__version__)
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"error: unknown command {name!r}; choose from {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0])
    parser = OneLineParser(prog=f"morphformer {name}", description=COMMANDS[name][1])
    module.add_arguments(parser)
    try:
        args = module.parse_args(parser, rest) if hasattr(module, "parse_args") else parser.parse_args(rest)
    except SystemExit as exit_:  # --help (0) or a bad flag (2, its line already printed)
        return exit_.code if isinstance(exit_.code, int) else 2
    # training installs its own handler, then restores this one; handlers are for the main thread only
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    try:
        check_common(args)
        return int(module.run(args) or 0)
    except TrainingStopped as stopped:
        print(f"stopped: {stopped}", file=sys.stderr)
        return 128 + stopped.signal_number
    except MorphformerError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:
        number = signal.SIGTERM if isinstance(interrupt, Terminated) else signal.SIGINT
        print(f"stopped: {number.name} before `{name}` finished", file=sys.stderr)
        return 128 + number
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
