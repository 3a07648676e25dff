"""`morphformer check --config FILE [--field=value ...]`: a training config's bindings checked
against its datasets and robots, before anything trains or is written.

`check_config(config)` reads each dataset's meta/ files only (features, tasks; no frames) and
checks: the robots resolve and fit the model; each dataset's state and action columns are its
robot's action joints (count and names, in order); its recorded action mode is the binding's
action space, and one robot has one camera map and action space; the environment state the model
reads (or localises) is bound, with at most the model's width; the tokenizer fits the model's
vocabulary and the longest prompt fits `max_token_len`. It returns what it resolved, as lines;
`morphformer train` runs it before it creates the run folder.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from morphformer.errors import ConfigError
from morphformer.train.commands import (
    parse_args,  # noqa: F401 (the CLI's hook: other flags override the config, as for train)
)
from morphformer.train.config import TrainConfig


def _env_state_width(spec, features: dict) -> int:
    return int(np.prod(features[spec.env_state_key]["shape"])) if spec.env_state_key else 0


def check_env_state(config: TrainConfig, widths: Sequence[int]) -> None:
    """Each dataset binds the environment state the model reads or localises (`widths[i]` is
    dataset i's, 0 = none), at most the model's width, and one robot's datasets bind it alike."""
    model = config.model
    reads = model.env_state_dim or model.env_state_in_prompt or model.localization_dim
    width = model.env_state_dim or model.localization_dim
    field = "env_state_dim" if model.env_state_dim else ("localization_dim" if width else "env_state_in_prompt")
    bound: dict[str, set[bool]] = {}
    for i, (spec, dims) in enumerate(zip(config.datasets, widths, strict=True)):
        if reads and not dims:
            raise ConfigError(
                f"datasets[{i}] ({spec.label}) binds no env_state_key but the model uses the environment state "
                f"(model.{field}); add env_state_key: observation.environment_state to it (a datasets list "
                "replaces the preset's, env_state_key included)"
            )
        if width and dims > width:
            raise ConfigError(
                f"datasets[{i}] ({spec.label}): its {spec.env_state_key} has {dims} dims, more than "
                f"model.{field}={width}; set --model.{field}={dims}"
            )
        bound.setdefault(spec.embodiment, set()).add(bool(dims))
    mixed = [name for name, kinds in bound.items() if len(kinds) > 1]
    if mixed:
        raise ConfigError(
            f"datasets of embodiment {mixed[0]!r}: some bind an env_state_key and some not; bind them alike"
        )


def check_config(config: TrainConfig) -> list[str]:
    """Checks the config's bindings (see the module's docstring); returns what it resolved, one
    line per model, robot and dataset. Raises a MorphformerError naming the first problem."""
    from morphformer.data.dataset import check_features, check_recorded_mode, column_keys, meta_root, open_metadata
    from morphformer.data.tokenizer import make_tokenizer
    from morphformer.data.transforms import build_prompt
    from morphformer.model.configuration import size_of, variant_of
    from morphformer.train.bindings import load_embodiments, make_transform

    if not config.datasets:
        raise ConfigError("the config has no datasets; add at least one (repo_id, embodiment, root)")
    model = config.model
    embodiments = load_embodiments(config)
    metas = [open_metadata(spec) for spec in config.datasets]
    for spec, meta in zip(config.datasets, metas, strict=True):
        check_features(spec, embodiments[spec.embodiment], meta.features)
        check_recorded_mode(spec, meta_root(spec))
    widths = [_env_state_width(spec, meta.features) for spec, meta in zip(config.datasets, metas, strict=True)]
    check_env_state(config, widths)
    tasks = [str(t) for meta in metas for t in meta.tasks.index]
    tokenizer = make_tokenizer(config.tokenizer, tasks, model.state_bins)
    if tokenizer.vocab_size > model.vocab_size:
        raise ConfigError(
            f"the tokenizer has {tokenizer.vocab_size} ids but the model has vocab_size {model.vocab_size}; "
            f"set --model.vocab_size={tokenizer.vocab_size} or use fewer task words"
        )
    transform = make_transform(config, model, tokenizer, {}, embodiments)  # camera maps and action spaces agree

    lines = [
        f"{config.name}: model {size_of(model) or 'custom'}/{variant_of(model.morphology) or 'custom morphology'}, "
        f"H={model.horizon}, max_action_dim {model.max_action_dim}, max_token_len {model.max_token_len}, "
        f"env_state_dim {model.env_state_dim}, image slots {', '.join(config.image_slots) or 'none'}; "
        f"tokenizer {config.tokenizer} ({tokenizer.vocab_size} ids)"
    ]
    for key, emb in embodiments.items():
        space = transform.action_spaces[emb.name]
        absolute = [n for n, relative in zip(emb.joint_names, space.relative, strict=True) if not relative]
        kept = f" ({', '.join(absolute)} absolute)" if space.kind == "delta" and absolute else ""
        lines.append(
            f"robot {emb.name} ({key}): {emb.num_joints} action joints {', '.join(emb.joint_names)}; "
            f"action space {space.kind}{kept}"
        )
    for i, (spec, meta, dims) in enumerate(zip(config.datasets, metas, widths, strict=True)):
        emb = embodiments[spec.embodiment]
        env_norm = np.ones(dims) if model.env_state_in_prompt and dims else None
        longest = max(
            (len(tokenizer.encode(build_prompt(str(t), np.ones(emb.num_joints), model.state_bins, env_norm))), str(t))
            for t in meta.tasks.index
        )
        if longest[0] > model.max_token_len:
            raise ConfigError(
                f"datasets[{i}] ({spec.label}): the prompt of task {longest[1]!r} is {longest[0]} tokens, more than "
                f"max_token_len={model.max_token_len}; set --model.max_token_len={longest[0]}"
            )
        cameras = {
            camera: transform.slot_of(emb.name, camera) for camera in (k.split(".")[-1] for k in meta.camera_keys)
        }
        camera_text = ", ".join(f"{c}->{s or 'unused'}" for c, s in cameras.items()) or "none"
        env_text = f"{spec.env_state_key} [{dims}]" if dims else "none"
        lines.append(
            f"datasets[{i}] {spec.label} -> {emb.name}: {meta.total_episodes} episodes, {meta.total_frames} frames at "
            f"{meta.fps} fps; state {spec.state_key} [{emb.num_joints}], action {'+'.join(column_keys(spec.action_key))} "
            f"[{emb.num_joints}]; env state {env_text}; cameras {camera_text}; weight {spec.weight:g}; "
            f"longest prompt {longest[0]}/{model.max_token_len} tokens"
        )
    return lines


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.allow_abbrev = False
    parser.epilog = "Any other --field=value overrides the config, as for `morphformer train`."
    parser.add_argument("--config", required=True, help="a preset name, a .yaml/.json file or a run folder")


def run(args: argparse.Namespace) -> int:
    from morphformer.train.presets import load_config

    config = load_config(args.config, args.overrides)
    print("\n".join(check_config(config)))
    print("ok: the bindings check out; nothing was written")
    return 0
