"""`TrainConfig`: everything a training run depends on, as one frozen dataclass, the model itself
included: `model` is a complete `Pi05Config` with its `MorphologyConfig` inside.

A config comes from a preset (`train/presets.py`), a YAML/JSON file or a checkpoint, then
command-line overrides of any field, nested ones by dotted path (`--lr=1e-4`,
`--model.morphology.topology=soft`, `--datasets.0.root=data/panda`; `key=value` too). draccus
turns the nested mapping into the typed dataclasses and each config class checks its own fields,
so a bad value fails naming its field (docs/design/config.md). Optimiser defaults are openpi's
pi0.5 fine-tuning ones (AdamW b=(0.9, 0.95), eps 1e-8, wd 1e-10, peak lr 2.5e-5, cosine to 2.5e-6,
clip 1.0).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import draccus

from morphformer.data.actions import ACTION_KINDS
from morphformer.data.dataset import DatasetSpec
from morphformer.decoding import decode, register_strict
from morphformer.errors import ConfigError
from morphformer.files import write_atomic
from morphformer.model.configuration import Pi05Config, get_config

Finetune = Literal["apft", "full"]
# Fields a resumed run must share with the checkpoint it continues (besides the robots it binds and
# whether `vision_lr` gives the tower a parameter group): the model, and the weights it trains.
RESUME_FIELDS = ("model", "tokenizer", "prompts", "image_slots", "finetune", "freeze_vision")
CONFIG_FILE = "config.yaml"  # the run folder's readable copy of its config


def _tiny() -> Pi05Config:
    return get_config("tiny")


@dataclass(frozen=True)
class TrainConfig:
    name: str = "custom"
    model: Pi05Config = field(default_factory=_tiny)  # the complete model config (sizes, morphology)
    datasets: tuple[DatasetSpec, ...] = ()
    init_weights: str = (
        ""  # pretrained pi0.5 weights for a fresh run: safetensors file/dir or hub id ("" = random init)
    )
    # A vision tower for a fresh run, loaded after init_weights: the `vision.*` tensors of a
    # safetensors file (e.g. written by `morphformer pretrain-vision`); "" = none.
    init_vision: str = ""
    tokenizer: str = "word"  # "word" (built from the tasks) or a PaliGemma SentencePiece path / hub id
    # Prompts the word tokenizer covers beyond the datasets' tasks: a base model's (`sim_base`) lists
    # the tasks it will be fine-tuned on, so that fine-tuning never meets an unknown word. A run
    # started from a morphformer checkpoint (`init_weights`) takes that checkpoint's tokenizer.
    prompts: tuple[str, ...] = ()
    image_slots: tuple[str, ...] = ("scene", "wrist")
    finetune: Finetune = "full"  # apft: VLM (SigLIP + projector + Gemma) frozen
    # The SigLIP tower alone is not trained (LeRobot pi0's freeze_vision_encoder): with init_weights
    # or init_vision it keeps the features it was given. apft freezes it anyway.
    freeze_vision: bool = False
    # The SigLIP tower's own peak lr under Full-FT (same warmup and cosine, scaled): a pretrained tower
    # fine-tuned gently while the rest trains at `lr`. null = the tower trains at `lr`.
    vision_lr: float | None = None
    batch_size: int = 8  # global, split over processes
    steps: int = 1000  # 0 with init_weights: those weights re-saved with this run's robots, untrained (zero-shot)
    lr: float = 2.5e-5  # peak
    min_lr: float = 2.5e-6  # end of the cosine
    warmup_steps: int = 100
    weight_decay: float = 1e-10
    betas: tuple[float, float] = (0.9, 0.95)
    grad_clip: float = 1.0
    ema_decay: float | None = None
    seed: int = 0
    save_interval: int = 1000
    log_interval: int = 50
    eval_interval: int = 0  # 0 = no periodic evaluation (a caller's `on_eval` hook runs it)
    keep_checkpoints: int = 3  # most recent step_* folders kept (0 = all)
    num_workers: int = 2
    # Random-shift augmentation of the training images (DrQ, Diffusion Policy): each camera image is
    # padded by this many pixels (edges replicated) and cropped back at a random offset. 0: none.
    image_shift: int = 0
    norm_max_samples: int = 100_000  # frames sampled for the q01/q99 statistics
    # used only on a GPU; the trainer sets `model.gradient_checkpointing` from it
    gradient_checkpointing: bool = True
    mixed_precision: Literal["auto", "bf16", "no"] = "auto"  # auto: bf16 autocast on a GPU that has it, fp32 on CPU
    fsdp: bool = (
        False  # shard weights, gradients and optimizer state over the processes (FSDP2, per layer): full-size Full-FT
    )
    wandb: bool = False
    output_dir: str = ""  # "" = runs/train/<name with / as _>

    def __post_init__(self) -> None:
        """Every field's type and range (docs/design/robustness.md); the model config checked its own."""
        for name in ("datasets", "image_slots", "betas", "prompts"):  # lists from Python callers are fine too
            if isinstance(getattr(self, name), list):
                object.__setattr__(self, name, tuple(getattr(self, name)))
        for name in STRING_FIELDS:
            _check_type(getattr(self, name), str, name)
        if not self.name:
            raise ConfigError("name must be a non-empty string")
        if not isinstance(self.model, Pi05Config):
            raise ConfigError(f"model must be a Pi05Config (a mapping of its fields in a file), got {self.model!r}")
        if self.finetune not in ("apft", "full"):
            raise ConfigError(f"finetune must be 'apft' or 'full', got {self.finetune!r}")
        if self.mixed_precision not in ("auto", "bf16", "no"):
            raise ConfigError(f"mixed_precision must be 'auto', 'bf16' or 'no', got {self.mixed_precision!r}")
        for name in BOOL_FIELDS:
            _check_type(getattr(self, name), bool, name)
        for name, low in INT_MINIMUM.items():
            _check_int(getattr(self, name), name, low)
        if self.steps == 0 and not self.init_weights:
            raise ConfigError(
                "steps must be >= 1, got 0 (0 only with init_weights: those weights saved as step 0 with this "
                "run's statistics, to evaluate them untrained)"
            )
        # AdamW steps each weight by about lr: above 1 a run only diverges (1e39 overflowed its float32 state)
        _check_float(self.lr, "lr", "> 0 and <= 1", lambda x: 0 < x <= 1)
        _check_float(self.min_lr, "min_lr", ">= 0", lambda x: 0 <= x < math.inf)
        if self.min_lr > self.lr:
            raise ConfigError(
                f"min_lr ({self.min_lr}) must be <= lr ({self.lr}): the cosine decays from lr to min_lr; lower min_lr too"
            )
        _check_float(self.weight_decay, "weight_decay", ">= 0", lambda x: 0 <= x < math.inf)
        _check_float(self.grad_clip, "grad_clip", "> 0 (inf: no clipping)", lambda x: x > 0)
        if self.vision_lr is not None:
            _check_float(self.vision_lr, "vision_lr", "> 0 and <= 1, or null", lambda x: 0 < x <= 1)
            if self.freeze_vision or self.finetune == "apft":
                why = "freeze_vision is true" if self.freeze_vision else "apft freezes the VLM"
                raise ConfigError(
                    f"vision_lr ({self.vision_lr}) is set but the tower is not trained ({why}); "
                    "set freeze_vision=false with finetune=full, or vision_lr=null"
                )
        if self.ema_decay is not None:
            _check_float(self.ema_decay, "ema_decay", "in (0, 1) or null", lambda x: 0 < x < 1)
        if not isinstance(self.betas, tuple) or len(self.betas) != 2:
            raise ConfigError(f"betas must be a list of two numbers in [0, 1), e.g. [0.9, 0.95]; got {self.betas!r}")
        for i, beta in enumerate(self.betas):
            _check_float(beta, f"betas[{i}]", "in [0, 1)", lambda x: 0 <= x < 1)
        if (
            not isinstance(self.image_slots, tuple)
            or not all(isinstance(s, str) and s for s in self.image_slots)
            or len(set(self.image_slots)) != len(self.image_slots)
        ):
            raise ConfigError(
                f"image_slots must be a list of distinct camera slot names, e.g. [scene, wrist] ([] = no camera); got {self.image_slots!r}"
            )
        if not isinstance(self.prompts, tuple) or not all(isinstance(p, str) and p for p in self.prompts):
            raise ConfigError(f"prompts must be a list of non-empty strings; got {self.prompts!r}")
        if not isinstance(self.datasets, tuple) or not all(isinstance(d, DatasetSpec) for d in self.datasets):
            raise ConfigError(
                f"datasets must be a list of dataset mappings (repo_id, embodiment, ...); got {self.datasets!r}"
            )
        for i, spec in enumerate(self.datasets):
            check_dataset_spec(spec, f"datasets[{i}]")

    @property
    def run_dir(self) -> Path:
        return Path(self.output_dir or f"runs/train/{self.name.replace('/', '_')}")

    def replace(self, **changes) -> TrainConfig:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain JSON/YAML values (tuples as lists), the model config nested: what `from_dict` reads back."""
        return draccus.encode(self)

    @classmethod
    def from_dict(cls, data: Any, source: str = "config") -> TrainConfig:
        """A complete or partial mapping of fields (missing ones take the defaults; a `model` given is
        complete), typed by draccus and checked by each config class."""
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: expected a mapping of TrainConfig fields, got {type(data).__name__}")
        gone = sorted({"variant", "model_overrides", "morphology_overrides"} & set(data))
        if gone or isinstance(data.get("model"), str):
            raise ConfigError(
                f"{source}: {', '.join(gone) or 'model: <preset name>'} is the old config format: the config now holds the model "
                "itself; start from a preset (`preset: sim_tiny/kt_mix_film`) and set model fields under `model:` "
                "(e.g. `model: {horizon: 32, morphology: {chunks: 4}}`; docs/design/config.md)"
            )
        return decode(cls, data, source)


# Field rules (TrainConfig.__post_init__); the table in docs/design/robustness.md lists them.
STRING_FIELDS = ("name", "init_weights", "init_vision", "tokenizer", "output_dir")
BOOL_FIELDS = ("freeze_vision", "gradient_checkpointing", "fsdp", "wandb")
INT_MINIMUM = {
    "batch_size": 1,
    "steps": 0,  # 0 only with init_weights (__post_init__)
    "save_interval": 1,
    "log_interval": 1,
    "norm_max_samples": 1,
    "warmup_steps": 0,
    "seed": 0,
    "eval_interval": 0,
    "keep_checkpoints": 0,
    "num_workers": 0,
    "image_shift": 0,
}


def _check_type(value: Any, kind: type, name: str) -> None:
    if not isinstance(value, kind):
        raise ConfigError(f"{name} must be a {kind.__name__}, got {value!r} ({type(value).__name__})")


def _check_int(value: Any, name: str, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    if value < low:
        raise ConfigError(f"{name} must be >= {low}, got {value}")


def _check_float(value: Any, name: str, rule: str, ok) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value) or not ok(value):
        raise ConfigError(f"{name} must be a number {rule}, got {value!r}")


def check_dataset_spec(spec: DatasetSpec, where: str) -> None:
    """Types and ranges of one dataset's fields."""
    for name in ("repo_id", "embodiment", "state_key"):
        value = getattr(spec, name)
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{where}.{name} must be a non-empty string, got {value!r}")
    keys = (spec.action_key,) if isinstance(spec.action_key, str) else spec.action_key
    if not isinstance(keys, tuple) or not keys or not all(isinstance(k, str) and k for k in keys):
        raise ConfigError(
            f"{where}.action_key must be a column name or a non-empty list of them, got {spec.action_key!r}"
        )
    if spec.action_space not in ACTION_KINDS:
        raise ConfigError(f"{where}.action_space must be one of {', '.join(ACTION_KINDS)}, got {spec.action_space!r}")
    for name in ("root", "video_backend", "env_state_key"):
        if getattr(spec, name) is not None and not isinstance(getattr(spec, name), str):
            raise ConfigError(f"{where}.{name} must be a string or null, got {getattr(spec, name)!r}")
    _check_float(spec.weight, f"{where}.weight", "> 0", lambda x: 0 < x < math.inf)
    _check_float(spec.episode_fraction, f"{where}.episode_fraction", "in (0, 1]", lambda x: 0 < x <= 1)
    _check_int(spec.episode_seed, f"{where}.episode_seed", 0)
    _check_type(spec.check_joint_names, bool, f"{where}.check_joint_names")
    for name in ("action_joints", "absolute_joints"):
        joints = getattr(spec, name)
        if joints is not None and (
            not isinstance(joints, tuple)
            or not all(isinstance(j, str) and j for j in joints)
            or (name == "action_joints" and not joints)
        ):
            raise ConfigError(f"{where}.{name} must be a list of joint names or null, got {joints!r}")
    if not isinstance(spec.cameras, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in spec.cameras.items()
    ):
        raise ConfigError(
            f"{where}.cameras must map dataset camera names to image slots (strings), got {spec.cameras!r}"
        )


register_strict(TrainConfig, "TrainConfig fields")


# ---- overrides ------------------------------------------------------------------------------


def with_overrides(config: TrainConfig, args: Sequence[str], source: str = "overrides") -> TrainConfig:
    """`config` with command-line overrides: `--key=value`, `--key value` or `key=value`, the key a
    dotted path into the config (`model.morphology.chunks`, `datasets.0.root`)."""
    tree = config.to_dict()
    for path, value, item in _parse_overrides(args):
        _set_path(tree, path, value, item)
    return TrainConfig.from_dict(tree, source)


def _parse_overrides(args: Sequence[str]) -> list[tuple[list[str], Any, str]]:
    items, out, i = list(args), [], 0
    while i < len(items):
        item, i = items[i], i + 1
        key, sep, text = item.removeprefix("--").partition("=")
        if not sep and item.startswith("--") and i < len(items) and not items[i].startswith("--"):
            sep, text, i = "=", items[i], i + 1  # `--key value`
        if not sep or not key or "" in key.split("."):
            raise ConfigError(f"override {item!r}: expected --key=value, e.g. --lr=1e-4 or --model.morphology.chunks=4")
        out.append((key.split("."), _value(text), item))
    return out


def _value(text: str) -> Any:
    """The text as written, for draccus to read as its field's type (`3` an int, `1e-4` a float,
    `true` a bool, `2024` a name, `007` a folder); YAML only where the text is null, a list or a mapping."""
    import yaml

    try:
        value = yaml.safe_load(text) if text else text
    except yaml.YAMLError:
        return text
    return value if value is None or isinstance(value, (list, dict)) else text


def _set_path(tree: dict, path: list[str], value: Any, item: str) -> None:
    """tree[path] = value, list entries by index; a missing mapping key is created (draccus then
    names it if it is no field)."""
    node: Any = tree
    for depth, part in enumerate(path):
        where = ".".join(path[:depth]) or "the config"
        last = depth == len(path) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ConfigError(f"override {item!r}: {where} has no entry {part!r} (it has {len(node)})")
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        else:
            raise ConfigError(f"override {item!r}: {where} is a value ({node!r}), not a mapping or list")


# ---- files ----------------------------------------------------------------------------------


def read_config_file(path: Path) -> dict:
    """A .yaml/.yml/.json file as a mapping (safe YAML: no tags that build objects or read other files)."""
    import yaml

    try:
        text = path.read_text()
        data = yaml.safe_load(text) if path.suffix in (".yaml", ".yml") else json.loads(text)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML ({err.problem or err.context}{where}); fix the file") from None
    except (OSError, ValueError, yaml.YAMLError) as err:
        raise ConfigError(f"{path}: cannot parse ({' '.join(str(err).split())}); fix the file") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of TrainConfig fields")
    return data


def merged(base: dict, changes: dict) -> dict:
    """`changes` over `base`: mappings merge key by key, anything else (lists included) is replaced."""
    out = dict(base)
    for key, value in changes.items():
        out[key] = merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def write_config_file(config: TrainConfig, path: Path) -> None:
    """The complete config as YAML (written atomically): `morphformer train
    --config <path>` reruns it."""
    import yaml

    head = "# morphformer TrainConfig, complete (docs/design/config.md): `morphformer train --config <this file>` reruns it\n"
    write_atomic(path, head + yaml.safe_dump(config.to_dict(), sort_keys=False))
