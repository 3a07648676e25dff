"""A checkpoint folder validated whole before anything uses it: `validate_checkpoint(dir)`.

`load_policy` (and so `eval`, `serve` and the study runner) and `train --resume` read a checkpoint
only through it. Every file the checkpoint holds (train/checkpoint.py has the layout) is checked
against a schema before its contents reach a model or an optimiser:

- the files: regular files only (a symlink or a folder in a file's place is refused), each under
  a size cap (the JSON files `MAX_JSON_BYTES`; the safetensors files what the model's parameter
  count implies); other entries of the folder (an `eval/` output folder) are never read;
- `config.json`: the format, `step` an int in [0, train.steps], the complete TrainConfig; every
  integer of its model config at most `MAX_CONFIG_INT` and the implied parameter count at most
  `MAX_PARAMETERS` (`implied_parameters`, arithmetic on the config, before the model is built on
  the meta device for its parameter shapes: no allocation from a huge `mlp_dim`);
- `embodiments.json`: the robots of exactly the config's dataset bindings, within the model's action dims;
- `norm_stats.json`: per robot `state`/`action` (optional `env_state`) each `{q01, q99}`, lists
  of finite numbers, q01 <= q99 (`load_norm_stats`), state and action of the robot's width;
- `tokenizer.json` (+ `tokenizer.model`): a word vocabulary of distinct strings with the special
  tokens, or the SentencePiece model beside it; at most the model's `vocab_size` ids;
- `model.safetensors` / `ema.safetensors`: float tensors of exactly the model's parameter names
  and shapes (the EMA: a subset), all finite;
- with `rank` (resuming): `training_state.safetensors` with the AdamW state of the trainable
  parameters (moments of their shapes, finite, `exp_avg_sq` >= 0; a `step` per parameter) and the
  LR scheduler's, and `rng_state_<rank>.safetensors` (torch, numpy and python RNG states).

The first problem found is a `CheckpointError` `<dir>/<file>: <what>; the checkpoint is corrupt,
use an earlier one`: it names the checkpoint and the file (the CLI: one line, exit 2).
"""

from __future__ import annotations

import dataclasses
import json
import math
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from morphformer.data.normalize import NORM_STATS_FILE, EmbodimentStats, load_norm_stats
from morphformer.data.tokenizer import (
    SENTENCEPIECE_FILE,
    SPECIAL_TOKENS,
    TOKENIZER_FILE,
    PromptTokenizer,
    load_tokenizer,
)
from morphformer.embodiment import Embodiment
from morphformer.errors import CheckpointError, MorphformerError
from morphformer.model.configuration import Pi05Config
from morphformer.train import checkpoint as ckpt
from morphformer.train.config import TrainConfig
from morphformer.train.state_io import load_state

MAX_JSON_BYTES = 64 * 2**20  # a checkpoint's JSON files: config, statistics, tokenizer, robots
MAX_WEIGHT = 1e6  # |w| of any weight or EMA value; trained pi0.5 weights stay far below
MAX_TOKENIZER_MODEL_BYTES = 64 * 2**20  # PaliGemma's SentencePiece model is 4 MiB
MAX_RNG_BYTES = 16 * 2**20
HEADER_SLACK_BYTES = 128 * 2**20  # a safetensors header beside its tensor bytes
MAX_CONFIG_INT = 2**20  # any integer of a model config (vocab_size 257,152 is the largest real one)
MAX_PARAMETERS = 20_000_000_000  # pi0.5 has 3.3 B
CORRUPT = "the checkpoint is corrupt, use an earlier one"


def _refuse(directory: Path, name: str, problem: str) -> CheckpointError:
    return CheckpointError(f"{Path(directory) / name}: {problem}; {CORRUPT}")


@dataclass(frozen=True)
class ValidCheckpoint:
    """A checkpoint that passed `validate_checkpoint`, its files read. `weights`/`ema`: name ->
    tensor; `training_state` ({"optimizer", "scheduler"}) and `rng_state` (None when this rank
    wrote none) only when validated for resuming."""

    directory: Path
    step: int
    config: TrainConfig
    embodiments: dict[str, Embodiment]  # by dataset binding
    norm_stats: dict[str, EmbodimentStats]
    tokenizer: PromptTokenizer
    weights: dict[str, torch.Tensor]
    ema: dict[str, torch.Tensor] | None
    training_state: dict | None = None
    rng_state: dict | None = None


def validate_checkpoint(path: Path, rank: int | None = None) -> ValidCheckpoint:
    """A step or run folder (then its latest step) -> its validated contents; `rank` also
    validates that process's training and RNG state (for `--resume`)."""
    directory = ckpt.resolve_checkpoint(Path(path))
    files = _checkpoint_files(directory)
    _check_size(directory, ckpt.CONFIG_JSON, MAX_JSON_BYTES)
    meta = ckpt.read_meta(directory)
    config = ckpt.saved_config(directory, meta)
    step = meta.get("step")
    if isinstance(step, bool) or not isinstance(step, int) or not 0 <= step <= config.steps:
        raise _refuse(
            directory, ckpt.CONFIG_JSON, f"step {step!r:.40} is not an integer in [0, {config.steps}] (its run's steps)"
        )
    model_config = config.model.replace(gradient_checkpointing=False)
    shapes = parameter_shapes(directory, model_config)
    weight_bytes = 4 * sum(math.prod(s) for s in shapes.values()) + HEADER_SLACK_BYTES
    for name, cap in (
        (ckpt.EMBODIMENTS_FILE, MAX_JSON_BYTES),
        (NORM_STATS_FILE, MAX_JSON_BYTES),
        (TOKENIZER_FILE, MAX_JSON_BYTES),
        ("model.safetensors", weight_bytes),
    ):
        if name not in files:
            raise _refuse(directory, name, "missing")
        _check_size(directory, name, cap)
    embodiments = _embodiments(directory, config, model_config)
    norm_stats = _norm_stats(directory, embodiments)
    tokenizer = _tokenizer(directory, files, model_config)
    weights = _tensors(directory, "model.safetensors", shapes, complete=True)
    ema = None
    if "ema.safetensors" in files:
        _check_size(directory, "ema.safetensors", weight_bytes)
        ema = _tensors(directory, "ema.safetensors", shapes, complete=False)
    state = rng = None
    if rank is not None:
        state = _training_state(directory, files, config, model_config, 3 * weight_bytes)
        rng = _rng_state(directory, files, rank)
    return ValidCheckpoint(directory, step, config, embodiments, norm_stats, tokenizer, weights, ema, state, rng)


# ---- files -----------------------------------------------------------------------------------


def _checkpoint_files(directory: Path) -> set[str]:
    """The names of the checkpoint's own files present; each must be a regular file."""
    own = {
        ckpt.CONFIG_JSON,
        ckpt.EMBODIMENTS_FILE,
        ckpt.TRAINING_STATE_FILE,
        NORM_STATS_FILE,
        TOKENIZER_FILE,
        SENTENCEPIECE_FILE,
        "model.safetensors",
        "ema.safetensors",
    }
    found = set()
    for entry in directory.iterdir():
        if entry.name in own or (entry.name.startswith("rng_state_") and entry.name.endswith(".safetensors")):
            mode = entry.lstat().st_mode
            if not stat.S_ISREG(mode):
                kind = "a symlink" if stat.S_ISLNK(mode) else "not a regular file"
                raise _refuse(directory, entry.name, f"is {kind}; a checkpoint holds regular files only")
            found.add(entry.name)
    return found


def _check_size(directory: Path, name: str, cap: int) -> None:
    size = (directory / name).lstat().st_size
    if size > cap:
        raise _refuse(directory, name, f"is {size:,} bytes, more than the {cap:,} this checkpoint's files may have")


def _json(directory: Path, name: str) -> Any:
    try:
        return json.loads((directory / name).read_text())
    except (OSError, ValueError, RecursionError) as err:
        raise _refuse(directory, name, f"not readable JSON ({' '.join(str(err).split())[:200]})") from None


# ---- the model's size and shapes ---------------------------------------------------------------


def _large_ints(config: Any, prefix: str = "model") -> list[str]:
    """`model.vlm.mlp_dim=...` for every integer field of the (nested) model config above MAX_CONFIG_INT."""
    out = []
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            out += _large_ints(value, f"{prefix}.{f.name}")
        elif isinstance(value, int) and not isinstance(value, bool) and value > MAX_CONFIG_INT:
            out.append(f"{prefix}.{f.name}={value:.3g}")
    return out


def implied_parameters(config: Pi05Config) -> int:
    """An estimate of the parameter count from the config alone (the matrices that dominate it:
    the embedding, each stack's attention and MLP, the vision tower), before anything is built."""

    def gemma(g) -> int:
        attention = g.width * g.head_dim * (2 * g.num_heads + 2 * g.num_kv_heads)
        return g.depth * (attention + 3 * g.width * g.mlp_dim)

    v = config.vision
    vision = v.depth * (4 * v.width**2 + 2 * v.width * v.mlp_dim) + 3 * v.patch_size**2 * v.width
    vision += config.image_tokens * v.width
    return config.vocab_size * config.vlm.width + gemma(config.vlm) + gemma(config.expert) + vision


def parameter_shapes(directory: Path, model_config: Pi05Config) -> dict[str, tuple[int, ...]]:
    """The model's state-dict names -> shapes, from a build on the meta device (no memory), once
    the config's size is known to be within bounds."""
    from morphformer.model import Pi05Policy

    large = _large_ints(model_config)
    if large:
        raise _refuse(directory, ckpt.CONFIG_JSON, f"{', '.join(large)}: model sizes are at most {MAX_CONFIG_INT:,}")
    implied = implied_parameters(model_config)
    if implied > MAX_PARAMETERS:
        raise _refuse(
            directory,
            ckpt.CONFIG_JSON,
            f"its model would have ~{implied:.3g} parameters, more than {MAX_PARAMETERS:.3g}",
        )
    try:
        with torch.device("meta"):
            model = Pi05Policy(model_config)
    except (RuntimeError, ValueError, OverflowError, MorphformerError) as err:
        raise _refuse(
            directory, ckpt.CONFIG_JSON, f"its model config does not build ({type(err).__name__}: {err})"
        ) from None
    return {name: tuple(t.shape) for name, t in model.state_dict().items()}


def _tensors(directory: Path, name: str, shapes: dict[str, tuple[int, ...]], complete: bool) -> dict[str, torch.Tensor]:
    """A safetensors file of the model's names and shapes (all of them when `complete`), read and
    checked float and finite."""
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(directory / name), framework="pt") as f:
            stored = {key: tuple(f.get_slice(key).get_shape()) for key in f.keys()}  # noqa: SIM118
            missing = sorted(set(shapes) - set(stored)) if complete else []
            unexpected = sorted(set(stored) - set(shapes))
            if missing or unexpected:
                raise _refuse(
                    directory,
                    name,
                    f"does not hold this model's tensors (missing {missing[:3]}, unexpected {unexpected[:3]})",
                )
            wrong = [k for k, s in stored.items() if s != shapes[k]]
            if wrong:
                raise _refuse(
                    directory,
                    name,
                    f"tensor {wrong[0]!r} has shape {stored[wrong[0]]}, the model's is {shapes[wrong[0]]}",
                )
            tensors = {key: f.get_tensor(key) for key in stored}
    except (OSError, SafetensorError, ValueError, RuntimeError) as err:
        raise _refuse(directory, name, f"unreadable weights ({' '.join(str(err).split())[:200]})") from None
    for key, tensor in tensors.items():
        if not tensor.is_floating_point():
            raise _refuse(directory, name, f"tensor {key!r} is {tensor.dtype}, not floating point")
    bad = non_finite(tensors)
    if bad:
        raise _refuse(directory, name, f"{len(bad)} of {len(tensors)} tensors hold NaN or inf (first {bad[0]!r})")
    # Finite yet far beyond any trained weight: such a value overflows the forward pass into inf actions.
    huge = [k for k, t in tensors.items() if t.numel() and float(t.abs().max()) > MAX_WEIGHT]
    if huge:
        peak = float(tensors[huge[0]].abs().max())
        raise _refuse(
            directory,
            name,
            f"tensor {huge[0]!r} holds a value of magnitude {peak:.3g}, above {MAX_WEIGHT:g}: not trained weights",
        )
    return tensors


def non_finite(tensors: dict[str, torch.Tensor]) -> list[str]:
    """Names of the tensors holding a NaN or inf (a DTensor shard: its local part)."""
    local = {k: getattr(t, "to_local", lambda t=t: t)() for k, t in tensors.items()}
    return [k for k, t in local.items() if t.is_floating_point() and not bool(torch.isfinite(t).all())]


# ---- robots, statistics, tokenizer -------------------------------------------------------------


def _embodiments(directory: Path, config: TrainConfig, model_config: Pi05Config) -> dict[str, Embodiment]:
    from morphformer.train.bindings import check_fits_model

    by_key = ckpt.stored_embodiments(directory)
    bound = {spec.embodiment for spec in config.datasets}
    if set(by_key) != bound:
        raise _refuse(directory, ckpt.EMBODIMENTS_FILE, f"holds {sorted(by_key)}, but the config binds {sorted(bound)}")
    try:
        check_fits_model(by_key, model_config)
    except MorphformerError as err:
        raise _refuse(directory, ckpt.EMBODIMENTS_FILE, str(err)) from None
    return by_key


def _norm_stats(directory: Path, embodiments: dict[str, Embodiment]) -> dict[str, EmbodimentStats]:
    stats = load_norm_stats(directory)  # the file's schema; then the robots' widths
    widths = {e.name: e.num_joints for e in embodiments.values()}
    if set(stats) != set(widths):
        raise _refuse(
            directory, NORM_STATS_FILE, f"holds statistics of {sorted(stats)}, the robots are {sorted(widths)}"
        )
    for name, s in stats.items():
        if (s.state.dim, s.action.dim) != (widths[name], widths[name]):
            raise _refuse(
                directory,
                NORM_STATS_FILE,
                f"{name!r} has {s.state.dim} state and {s.action.dim} action dims, the robot {widths[name]} joints",
            )
    return stats


def _tokenizer(directory: Path, files: set[str], model_config: Pi05Config) -> PromptTokenizer:
    data = _json(directory, TOKENIZER_FILE)
    kind = data.get("kind") if isinstance(data, dict) else None
    if kind == "word":
        vocab = data.get("vocab")
        if (
            not isinstance(vocab, list)
            or not all(isinstance(w, str) for w in vocab)
            or len(set(vocab)) != len(vocab)
            or not set(SPECIAL_TOKENS) <= set(vocab)
        ):
            raise _refuse(
                directory, TOKENIZER_FILE, f"'vocab' must be a list of distinct strings holding {list(SPECIAL_TOKENS)}"
            )
    elif kind == "sentencepiece":
        if data.get("model_file") != SENTENCEPIECE_FILE or SENTENCEPIECE_FILE not in files:
            raise _refuse(
                directory, TOKENIZER_FILE, f"a SentencePiece tokenizer needs its {SENTENCEPIECE_FILE} beside it"
            )
        _check_size(directory, SENTENCEPIECE_FILE, MAX_TOKENIZER_MODEL_BYTES)
    else:
        raise _refuse(directory, TOKENIZER_FILE, "expected {'kind': 'word' | 'sentencepiece', ...}")
    tokenizer = load_tokenizer(directory)
    if tokenizer.vocab_size > model_config.vocab_size:
        raise _refuse(
            directory,
            TOKENIZER_FILE,
            f"has {tokenizer.vocab_size} ids, more than the model's vocab_size {model_config.vocab_size}",
        )
    return tokenizer


# ---- training and RNG state ---------------------------------------------------------------------


def _finite_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _training_state(directory: Path, files: set[str], config: TrainConfig, model_config: Pi05Config, cap: int) -> dict:
    """{"optimizer": AdamW's state dict over the trainable parameters, "scheduler": LambdaLR's}."""
    name = ckpt.TRAINING_STATE_FILE
    if name not in files:
        raise CheckpointError(
            f"{directory}: no {name}; the checkpoint is incomplete: "
            "start a new run (a new --output) or resume from a complete checkpoint"
        )
    _check_size(directory, name, cap)
    state = load_state(directory / name)
    try:
        if not isinstance(state, dict) or not {"optimizer", "scheduler"} <= set(state):
            raise ValueError("no optimizer/scheduler")
        _check_optimizer(state["optimizer"], trainable_shapes(config, model_config))
        scheduler = state["scheduler"]
        if not isinstance(scheduler, dict):
            raise ValueError("the scheduler state is not a mapping")
        epoch = scheduler.get("last_epoch")
        if isinstance(epoch, bool) or not isinstance(epoch, int) or not 0 <= epoch <= config.steps:
            raise ValueError(f"scheduler last_epoch {epoch!r:.40} is not an integer in [0, {config.steps}]")
        lrs = scheduler.get("base_lrs")
        if not isinstance(lrs, list) or not all(_finite_number(v) and v >= 0 for v in lrs):
            raise ValueError("scheduler base_lrs must be a list of finite numbers >= 0")
    except ValueError as err:
        raise _refuse(directory, name, f"invalid training state ({err})") from None
    return state


def trainable_shapes(config: TrainConfig, model_config: Pi05Config) -> list[tuple[int, ...]]:
    """The shapes of the parameters the optimiser steps, in its order (the trainer's groups)."""
    from morphformer.model import Pi05Policy
    from morphformer.train.trainer import frozen_modules, param_groups  # the trainer's own choice of them

    with torch.device("meta"):
        policy = Pi05Policy(model_config)
    for module in frozen_modules(policy, config.finetune, config.freeze_vision):
        module.requires_grad_(False)
    trainable, _ = param_groups({n: p for n, p in policy.named_parameters() if p.requires_grad}, config)
    return [tuple(p.shape) for p in trainable.values()]


def _check_optimizer(optimizer: Any, shapes: list[tuple[int, ...]]) -> None:
    if not isinstance(optimizer, dict) or not {"state", "param_groups"} <= set(optimizer):
        raise ValueError("the optimizer state has no 'state' and 'param_groups'")
    groups = optimizer["param_groups"]
    if not isinstance(groups, list) or not all(
        isinstance(g, dict) and isinstance(g.get("params"), list) for g in groups
    ):
        raise ValueError("param_groups must be a list of mappings with 'params'")
    indices = [i for g in groups for i in g["params"]]
    if indices != list(range(len(shapes))):
        raise ValueError(f"param_groups index {len(indices)} parameters, the model trains {len(shapes)}")
    for g in groups:
        for key in ("lr", "eps", "weight_decay"):
            if not _finite_number(g.get(key)) or g[key] < 0:
                raise ValueError(f"param_groups {key} {g.get(key)!r:.40} is not a finite number >= 0")
    state = optimizer["state"]
    if not isinstance(state, dict) or not all(isinstance(i, int) and 0 <= i < len(shapes) for i in state):
        raise ValueError("the optimizer's 'state' must map parameter indices to their moments")
    for i, moments in state.items():
        if not isinstance(moments, dict) or not {"step", "exp_avg", "exp_avg_sq"} <= set(moments):
            raise ValueError(f"parameter {i}: no step, exp_avg, exp_avg_sq")
        step = moments["step"]
        if (
            not isinstance(step, torch.Tensor)
            or step.numel() != 1
            or not step.is_floating_point()
            or not step.isfinite().all()
        ):
            raise ValueError(f"parameter {i}: 'step' is not a finite scalar tensor")
        for key in ("exp_avg", "exp_avg_sq"):
            moment = moments[key]
            if not isinstance(moment, torch.Tensor) or not moment.is_floating_point():
                raise ValueError(f"parameter {i}: {key} is not a float tensor")
            if tuple(moment.shape) != shapes[i]:
                raise ValueError(f"parameter {i}: {key} has shape {tuple(moment.shape)}, the parameter {shapes[i]}")
            if not bool(torch.isfinite(moment).all()):
                raise ValueError(f"parameter {i}: {key} holds NaN or inf")
        if bool((moments["exp_avg_sq"] < 0).any()):
            raise ValueError(f"parameter {i}: exp_avg_sq holds negative values")


def _rng_state(directory: Path, files: set[str], rank: int) -> dict | None:
    """This rank's RNG state (None when fewer processes wrote the checkpoint): torch's a uint8
    tensor, cuda's a list of them, numpy's [kind, 624 keys, pos, has_gauss, gauss], python's
    [version, 625 ints, gauss or None]."""
    name = f"rng_state_{rank}.safetensors"
    if name not in files:
        return None
    _check_size(directory, name, MAX_RNG_BYTES)
    state = load_state(directory / name)
    try:
        if not isinstance(state, dict) or not {"torch", "cuda", "numpy", "python"} <= set(state):
            raise ValueError("expected torch, cuda, numpy and python states")
        tensors = [state["torch"], *(state["cuda"] if isinstance(state["cuda"], list) else [None])]
        if not all(isinstance(t, torch.Tensor) and t.dtype == torch.uint8 and t.dim() == 1 for t in tensors):
            raise ValueError("torch and cuda RNG states must be uint8 tensors")
        if state["torch"].numel() != torch.get_rng_state().numel():
            raise ValueError(f"the torch state has {state['torch'].numel()} bytes, not {torch.get_rng_state().numel()}")
        numpy_state, python_state = state["numpy"], state["python"]
        if not (
            isinstance(numpy_state, list)
            and len(numpy_state) == 5
            and numpy_state[0] == "MT19937"
            and isinstance(numpy_state[1], list)
            and len(numpy_state[1]) == 624
            and all(isinstance(k, int) and 0 <= k < 2**32 for k in numpy_state[1])
            and isinstance(numpy_state[2], int)
            and 0 <= numpy_state[2] <= 624
            and numpy_state[3] in (0, 1)
            and _finite_number(numpy_state[4])
        ):
            raise ValueError("the numpy state is not [MT19937, 624 keys, pos, has_gauss, gauss]")
        if not (
            isinstance(python_state, list)
            and len(python_state) == 3
            and isinstance(python_state[1], list)
            and len(python_state[1]) == 625
            and all(isinstance(k, int) and 0 <= k < 2**32 for k in python_state[1][:-1])
            and (python_state[2] is None or _finite_number(python_state[2]))
        ):
            raise ValueError("the python state is not [version, 625 ints, gauss]")
    except ValueError as err:
        raise _refuse(directory, name, f"invalid RNG state ({err})") from None
    return state
