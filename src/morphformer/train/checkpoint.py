"""Checkpoints: reading and writing the folders that hold everything to resume training exactly,
or to run the policy on a robot (morphformer/policy.py loads that).

Layout of `<run>/checkpoints/step_00001000/` (written into `step_00001000.tmp`, then renamed,
so a folder named `step_*` is always complete):

    model.safetensors      all policy weights (float32)
    ema.safetensors        EMA of the trainable weights (when `ema_decay` is set)
    config.json            {"format", "step", "train": the complete TrainConfig (its Pi05Config inside), "embodiments"}
    norm_stats.json        per-embodiment q01/q99 of state and actions
    tokenizer.json         (+ tokenizer.model for SentencePiece)
    embodiments.json       every robot the run binds, resolved (joints, graph, descriptors): the
                           checkpoint needs no robot description file to load
    training_state.safetensors   optimizer, LR scheduler (tensors + a JSON header, `state_io.py`)
    rng_state_<rank>.safetensors torch / numpy / python RNG states of each process, the same way

A checkpoint describes itself: loading it reads nothing but its folder (not the presets, which
may have changed since, nor the robot description files, which may be gone). Nothing in it is a
pickle: loading one from someone else cannot run code. Checkpoints of formats 1 and 2 (which
named a model preset) are refused with that reason; format 1 also pickled its training state.
Old step folders are pruned by renaming them to `.pruned-step_*` first, so a kill at any moment
never leaves a half-deleted `step_*` folder; leftovers are removed by the next prune.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import draccus
import torch
from draccus.utils import flatten

from morphformer.data.normalize import EmbodimentStats, save_norm_stats
from morphformer.data.tokenizer import PromptTokenizer
from morphformer.embodiment import Embodiment
from morphformer.embodiment.serialize import (
    embodiment_from_dict,
    embodiment_to_dict,
    same_robot,
)
from morphformer.errors import CheckpointError, ConfigError, EmbodimentError
from morphformer.train.config import RESUME_FIELDS, TrainConfig
from morphformer.train.state_io import rng_state, save_state

FORMAT_VERSION = 3  # 3: the complete config (format 2 named a model preset; 1 also pickled its training state)
CONFIG_JSON = "config.json"
STEP_PREFIX = "step_"
TMP_SUFFIX = ".tmp"
PRUNED_PREFIX = ".pruned-"  # an old step folder being deleted: never a step_* name
EMBODIMENTS_FILE = "embodiments.json"
TRAINING_STATE_FILE = "training_state.safetensors"


def step_dir(run_dir: Path, step: int) -> Path:
    return Path(run_dir) / "checkpoints" / f"{STEP_PREFIX}{step:08d}"


def list_checkpoints(run_dir: Path) -> list[Path]:
    """Complete step folders of a run, oldest first (`.tmp` folders of an interrupted save are not)."""
    root = Path(run_dir) / "checkpoints"
    if not root.is_dir():
        return []
    found = [
        p for p in root.iterdir() if p.is_dir() and p.name.startswith(STEP_PREFIX) and not p.name.endswith(TMP_SUFFIX)
    ]
    return sorted(found, key=lambda p: p.name)


def resolve_checkpoint(path: Path) -> Path:
    """A step folder as is; a run folder (or its checkpoints/) -> its latest complete step."""
    path = Path(path)
    if (path / CONFIG_JSON).is_file():
        return path
    run = path.parent if path.name == "checkpoints" else path
    found = list_checkpoints(run)
    if not found:
        raise CheckpointError(
            f"{path}: no checkpoint (no config.json, no checkpoints/step_* folder); pass the folder `morphformer train` wrote"
        )
    return found[-1]


def save_embodiments(embodiments: Mapping[str, Embodiment], directory: Path) -> None:
    data = {key: embodiment_to_dict(e) for key, e in embodiments.items()}
    (Path(directory) / EMBODIMENTS_FILE).write_text(json.dumps(data, indent=1))


def stored_embodiments(directory: Path) -> dict[str, Embodiment]:
    """The robots a checkpoint was trained with, by dataset binding."""
    path = Path(directory) / EMBODIMENTS_FILE
    if not path.is_file():
        raise CheckpointError(f"{path}: missing; the checkpoint is incomplete, use an earlier one")
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            raise ValueError("not a mapping")
        return {key: embodiment_from_dict(value, f"{path} [{key!r}]") for key, value in data.items()}
    except (OSError, ValueError, EmbodimentError) as err:
        raise CheckpointError(
            f"{path}: unreadable embodiments ({err}); the checkpoint is corrupt, use an earlier one"
        ) from None


def check_same_embodiments(directory: Path, embodiments: Mapping[str, Embodiment]) -> None:
    """A resumed run must bind the robots its checkpoint was trained with (a description edited
    since would silently change the FiLM inputs and graph)."""
    stored = stored_embodiments(directory)
    for key, e in embodiments.items():
        if key in stored and not same_robot(stored[key], e):
            raise CheckpointError(
                f"{directory}: embodiment {key!r} ({e.source}) is not the robot this checkpoint was trained with "
                "(joints, graph or descriptors differ); restore its description or start a new run (a new --output)"
            )


# ---- writing ------------------------------------------------------------------------------


def tmp_dir_of(final: Path) -> Path:
    return final.with_name(final.name + TMP_SUFFIX)


def write_rank_state(final: Path, rank: int) -> None:
    """Every process writes its RNG state into the temporary folder (before the rank-0 rename)."""
    tmp = tmp_dir_of(final)
    tmp.mkdir(parents=True, exist_ok=True)
    save_state(rng_state(), tmp / f"rng_state_{rank}.safetensors")


@dataclass(frozen=True)
class RunSetup:
    """What a training run fixes at its start, and every checkpoint saves beside its weights and
    training state: the complete config, the tokenizer, the normalisation statistics and the robots
    (by dataset binding)."""

    config: TrainConfig
    tokenizer: PromptTokenizer
    norm_stats: dict[str, EmbodimentStats]
    embodiments: dict[str, Embodiment]


def write_checkpoint(
    final: Path,
    step: int,
    run: RunSetup,
    weights: Mapping[str, torch.Tensor],
    training_state: dict,
    ema: dict[str, torch.Tensor] | None = None,
) -> Path:
    """Rank 0: weights (the policy's full state dict), the run's setup and training state
    ({"optimizer", "scheduler"} state dicts) into `<final>.tmp`, then one rename."""
    from safetensors.torch import save_file

    tmp = tmp_dir_of(final)
    tmp.mkdir(parents=True, exist_ok=True)
    save_file({k: v.detach().cpu().contiguous() for k, v in weights.items()}, str(tmp / "model.safetensors"))
    if ema is not None:
        save_file({k: v.cpu().contiguous() for k, v in ema.items()}, str(tmp / "ema.safetensors"))
    meta = {
        "format": FORMAT_VERSION,
        "step": step,
        "train": run.config.to_dict(),
        "embodiments": {key: {"name": e.name, "joints": e.joint_names} for key, e in run.embodiments.items()},
    }
    (tmp / CONFIG_JSON).write_text(json.dumps(meta, indent=1))
    save_norm_stats(run.norm_stats, tmp)
    run.tokenizer.save(tmp)
    save_embodiments(run.embodiments, tmp)
    save_state(training_state, tmp / TRAINING_STATE_FILE)
    if final.exists():  # a re-save of the same step (e.g. after a resume that ended at once)
        _delete(final)
    tmp.rename(final)
    return final


def _delete(folder: Path) -> None:
    """Rename out of the `step_*` namespace, then delete: a kill during the deletion leaves a
    `.pruned-*` folder (ignored, removed by the next prune), never a half-deleted step folder."""
    doomed = folder.with_name(PRUNED_PREFIX + folder.name)
    if doomed.exists():
        shutil.rmtree(doomed, ignore_errors=True)
    folder.rename(doomed)
    shutil.rmtree(doomed, ignore_errors=True)


def prune_checkpoints(run_dir: Path, keep: int) -> None:
    """Keep the `keep` latest step folders (0 = all); also removes leftovers of an interrupted prune."""
    root = Path(run_dir) / "checkpoints"
    if root.is_dir():
        for leftover in root.glob(PRUNED_PREFIX + "*"):
            shutil.rmtree(leftover, ignore_errors=True)
    if keep > 0:
        for old in list_checkpoints(run_dir)[:-keep]:
            _delete(old)


# ---- reading ------------------------------------------------------------------------------


def read_meta(directory: Path) -> dict:
    """The checkpoint's config.json (format 3); an older format is refused, its files unopened."""
    path = Path(directory) / CONFIG_JSON
    try:
        meta = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise CheckpointError(f"{path}: unreadable checkpoint config ({err})") from err
    if isinstance(meta, dict) and meta.get("format") in (1, 2):
        pickled = (
            " (and its training_state.pt is a pickle, which is never loaded: it could run code)"
            if (path.parent / "training_state.pt").exists()
            else ""
        )
        raise CheckpointError(
            f"{path.parent}: checkpoint format {meta['format']} predates self-describing checkpoints: it names a model preset "
            f"instead of holding its model config{pickled}; retrain with this version (docs/design/config.md)"
        )
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_VERSION or not isinstance(meta.get("train"), dict):
        raise CheckpointError(f"{path}: not a morphformer checkpoint (format {FORMAT_VERSION})")
    return meta


def saved_config(directory: Path, meta: dict | None = None) -> TrainConfig:
    """The complete config a checkpoint was trained with (from `meta`, its `read_meta`, when the
    caller has read it already)."""
    meta = read_meta(directory) if meta is None else meta
    try:
        return TrainConfig.from_dict(meta["train"], str(Path(directory) / CONFIG_JSON))
    except ConfigError as err:
        raise CheckpointError(f"{err}; the checkpoint is corrupt, use an earlier one") from None


def _differences(name: str, saved: Any, config: Any) -> list[str]:
    """`name` differs between checkpoint and config: one entry per differing leaf field of a config
    (`model.morphology.chunks: checkpoint 1 vs config 4`)."""
    if dataclasses.is_dataclass(saved) and dataclasses.is_dataclass(config):
        a, b = flatten(draccus.encode(saved), name), flatten(draccus.encode(config), name)
        return [
            f"{key}: checkpoint {a.get(key)!r} vs config {b.get(key)!r}"
            for key in {**a, **b}
            if a.get(key) != b.get(key)
        ]
    return [] if saved == config else [f"{name}: checkpoint {saved!r} vs config {config!r}"]


def check_compatible(directory: Path, config: TrainConfig) -> None:
    """A run resumed from `directory` must build the same model, train the same weights in the same
    parameter groups (the optimiser state it loads) and bind the same embodiments (gradient
    checkpointing aside: the trainer chooses it per device)."""
    saved = saved_config(directory)
    saved = saved.replace(model=saved.model.replace(gradient_checkpointing=config.model.gradient_checkpointing))
    diffs = [d for name in RESUME_FIELDS for d in _differences(name, getattr(saved, name), getattr(config, name))]
    bindings = [sorted({(d.embodiment, d.action_joints) for d in c.datasets}) for c in (saved, config)]
    if bindings[0] != bindings[1]:
        diffs.append(f"embodiments: checkpoint {bindings[0]} vs config {bindings[1]}")
    if (saved.vision_lr is None) != (config.vision_lr is None):  # the saved optimiser state's groups
        diffs.append(f"vision_lr: checkpoint {saved.vision_lr!r} vs config {config.vision_lr!r}")
    if diffs:
        raise CheckpointError(
            f"{directory} was written by another config ({'; '.join(diffs)}); use a new --output or the matching config"
        )


def load_weights(directory: Path, name: str = "model.safetensors") -> dict[str, torch.Tensor]:
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(directory) / name
    try:
        return load_file(str(path))
    except (OSError, SafetensorError) as err:
        raise CheckpointError(
            f"{path}: unreadable weights ({err}); the checkpoint is corrupt, use an earlier one"
        ) from err


def load_into(policy: torch.nn.Module, weights: dict[str, torch.Tensor], where: Path, strict: bool = True) -> None:
    try:
        missing, unexpected = policy.load_state_dict(weights, strict=False)
    except RuntimeError as err:  # shape mismatches
        raise CheckpointError(f"{where}: weights do not fit the model ({str(err).splitlines()[0]})") from err
    if unexpected or (strict and missing):
        raise CheckpointError(
            f"{where}: weights do not fit the model (missing {missing[:3]}, unexpected {unexpected[:3]})"
        )
