"""`TrainConfig`: everything a training run depends on, as one frozen dataclass.

Loaded from a preset name (`train/presets.py`), a YAML/JSON file, or a saved checkpoint's
`config.json`; then `key=value` overrides (dotted for nested fields: `model_overrides.horizon=32`, `morphology_overrides.chunks=4`,
`datasets.0.root=data/panda`). Optimiser defaults are openpi's pi0.5 fine-tuning ones
(AdamW b=(0.9, 0.95), eps 1e-8, wd 1e-10, peak lr 2.5e-5, cosine to 2.5e-6, clip 1.0).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from morphformer.data.actions import ACTION_KINDS
from morphformer.data.dataset import DatasetSpec
from morphformer.errors import ConfigError
from morphformer.model.configuration import Pi05Config, get_config

Finetune = Literal["apft", "full"]
# Fields a resumed run or a loaded checkpoint must share with the config it was written by.
MODEL_FIELDS = ("model", "variant", "model_overrides", "morphology_overrides", "tokenizer", "image_slots")


@dataclass(frozen=True)
class TrainConfig:
    name: str = "custom"
    model: str = "tiny"  # model preset in morphformer.model.configuration.PRESETS
    variant: str = "baseline"  # one of MORPHOLOGY_VARIANTS
    model_overrides: dict[str, Any] = field(default_factory=dict)  # Pi05Config fields, e.g. horizon
    morphology_overrides: dict[str, Any] = field(default_factory=dict)  # MorphologyConfig fields, e.g. chunks=4
    datasets: tuple[DatasetSpec, ...] = ()
    init_weights: str = ""  # pretrained pi0.5 weights for a fresh run: safetensors file/dir or hub id ("" = random init)
    tokenizer: str = "word"  # "word" (built from the tasks) or a PaliGemma SentencePiece path / hub id
    image_slots: tuple[str, ...] = ("scene", "wrist")
    finetune: Finetune = "full"  # apft: VLM (SigLIP + projector + Gemma) frozen
    batch_size: int = 8  # global, split over processes
    steps: int = 1000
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
    norm_max_samples: int = 100_000  # frames sampled for the q01/q99 statistics
    gradient_checkpointing: bool = True  # used only on a GPU
    mixed_precision: Literal["auto", "bf16", "no"] = "auto"  # auto: bf16 autocast on a GPU that has it, fp32 on CPU
    fsdp: bool = False  # shard weights, gradients and optimizer state over the processes (FSDP2, per layer): full-size Full-FT
    wandb: bool = False
    output_dir: str = ""  # "" = runs/train/<name with / as _>

    def __post_init__(self) -> None:
        """Every field's type and range (docs/design/robustness.md); the model overrides are
        type-checked and the model config is built once, so a bad one fails here, not in training."""
        for name in ("datasets", "image_slots", "betas"):  # lists from Python callers are fine too
            if isinstance(getattr(self, name), list):
                object.__setattr__(self, name, tuple(getattr(self, name)))
        for name in STRING_FIELDS:
            _check_type(getattr(self, name), str, name)
        if not self.name:
            raise ConfigError("name must be a non-empty string")
        if self.finetune not in ("apft", "full"):
            raise ConfigError(f"finetune must be 'apft' or 'full', got {self.finetune!r}")
        if self.mixed_precision not in ("auto", "bf16", "no"):
            raise ConfigError(f"mixed_precision must be 'auto', 'bf16' or 'no', got {self.mixed_precision!r}")
        for name in BOOL_FIELDS:
            _check_type(getattr(self, name), bool, name)
        for name, low in INT_MINIMUM.items():
            _check_int(getattr(self, name), name, low)
        _check_float(self.lr, "lr", "> 0", lambda x: x > 0 and math.isfinite(x))
        _check_float(self.min_lr, "min_lr", ">= 0", lambda x: 0 <= x < math.inf)
        if self.min_lr > self.lr:
            raise ConfigError(f"min_lr ({self.min_lr}) must be <= lr ({self.lr}): the cosine decays from lr to min_lr; lower min_lr too")
        _check_float(self.weight_decay, "weight_decay", ">= 0", lambda x: 0 <= x < math.inf)
        _check_float(self.grad_clip, "grad_clip", "> 0 (inf: no clipping)", lambda x: x > 0)
        if self.ema_decay is not None:
            _check_float(self.ema_decay, "ema_decay", "in (0, 1) or null", lambda x: 0 < x < 1)
        if not isinstance(self.betas, tuple) or len(self.betas) != 2:
            raise ConfigError(f"betas must be a list of two numbers in [0, 1), e.g. [0.9, 0.95]; got {self.betas!r}")
        for i, beta in enumerate(self.betas):
            _check_float(beta, f"betas[{i}]", "in [0, 1)", lambda x: 0 <= x < 1)
        if (not isinstance(self.image_slots, tuple)
                or not all(isinstance(s, str) and s for s in self.image_slots) or len(set(self.image_slots)) != len(self.image_slots)):  # fmt: skip
            raise ConfigError(f"image_slots must be a list of distinct camera slot names, e.g. [scene, wrist] ([] = no camera); got {self.image_slots!r}")
        if not isinstance(self.datasets, tuple) or not all(isinstance(d, DatasetSpec) for d in self.datasets):
            raise ConfigError(f"datasets must be a list of dataset mappings (repo_id, embodiment, ...); got {self.datasets!r}")
        for i, spec in enumerate(self.datasets):
            check_dataset_spec(spec, f"datasets[{i}]")
        object.__setattr__(self, "model_overrides", _checked_overrides(self.model_overrides, "model_overrides", _model_fields()))
        object.__setattr__(self, "morphology_overrides",
                           _checked_overrides(self.morphology_overrides, "morphology_overrides", _morphology_fields()))  # fmt: skip
        self.model_config()  # unknown preset/variant, overrides the model refuses

    @property
    def run_dir(self) -> Path:
        return Path(self.output_dir or f"runs/train/{self.name.replace('/', '_')}")

    def model_config(self) -> Pi05Config:
        """preset x variant, then `model_overrides` and `morphology_overrides` (the paper's ablations:
        chunks G, aux_tokens M, topology_init, encoder, ...)."""
        try:
            config = get_config(self.model, self.variant, **self.model_overrides)
            if self.morphology_overrides:
                config = config.replace(morphology=dataclasses.replace(config.morphology, **self.morphology_overrides))
        except (TypeError, ValueError) as err:
            raise ConfigError(f"model_overrides {self.model_overrides} / morphology_overrides {self.morphology_overrides}: {err}") from err
        return config

    def replace(self, **changes) -> "TrainConfig":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict, source: str = "config") -> "TrainConfig":
        types = {f.name: f.type for f in dataclasses.fields(cls)}
        known = set(types)
        unknown = set(data) - known
        if unknown:
            raise ConfigError(f"{source}: unknown field(s) {', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}")
        data = {name: _coerce(value, types[name], f"{source}: {name}") for name, value in data.items()}
        if "datasets" in data:
            if not isinstance(data["datasets"], (list, tuple)):
                raise ConfigError(f"{source}: datasets must be a list of dataset mappings (repo_id, embodiment, ...); got {data['datasets']!r}")
            data["datasets"] = tuple(_dataset_spec(d, f"{source}: datasets[{i}]") for i, d in enumerate(data["datasets"]))
        for name, example in (("image_slots", "[scene, wrist]"), ("betas", "[0.9, 0.95]")):
            if name in data:
                if not isinstance(data[name], (list, tuple)):
                    raise ConfigError(f"{source}: {name} must be a list, e.g. {example}; got {data[name]!r}")
                data[name] = tuple(data[name])
        try:
            return cls(**data)
        except ConfigError as err:
            raise ConfigError(f"{source}: {err}") from None


# Field rules (TrainConfig.__post_init__); the table in docs/design/robustness.md lists them.
STRING_FIELDS = ("name", "model", "variant", "init_weights", "tokenizer", "output_dir")
BOOL_FIELDS = ("gradient_checkpointing", "fsdp", "wandb")
INT_MINIMUM = {
    "batch_size": 1, "steps": 1, "save_interval": 1, "log_interval": 1, "norm_max_samples": 1,
    "warmup_steps": 0, "seed": 0, "eval_interval": 0, "keep_checkpoints": 0, "num_workers": 0,
}  # fmt: skip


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
        raise ConfigError(f"{where}.action_key must be a column name or a non-empty list of them, got {spec.action_key!r}")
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
        if joints is not None and (not isinstance(joints, tuple) or not all(isinstance(j, str) and j for j in joints)
                                   or (name == "action_joints" and not joints)):  # fmt: skip
            raise ConfigError(f"{where}.{name} must be a list of joint names or null, got {joints!r}")
    if not isinstance(spec.cameras, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in spec.cameras.items()):
        raise ConfigError(f"{where}.cameras must map dataset camera names to image slots (strings), got {spec.cameras!r}")


def _fields_of(cls: type) -> dict[str, tuple[Any, Any]]:
    """name -> (type, default) of a config dataclass."""
    hints = typing.get_type_hints(cls)
    return {f.name: (hints[f.name], f.default) for f in dataclasses.fields(cls)}


@functools.cache
def _model_fields() -> dict[str, tuple[Any, Any]]:
    from morphformer.model.configuration import Pi05Config

    return _fields_of(Pi05Config)


@functools.cache
def _morphology_fields() -> dict[str, tuple[Any, Any]]:
    from morphformer.model.configuration import MorphologyConfig

    return _fields_of(MorphologyConfig)


def _checked_overrides(overrides: Any, where: str, fields: dict[str, tuple[Any, Any]]) -> dict[str, Any]:
    """`model_overrides` / `morphology_overrides`: known scalar fields with values of their type
    (numbers finite and > 0, or >= 0 where the field's default is 0, e.g. aux_tokens; Literal
    fields one of their choices); ints and YAML strings are converted where a float is meant."""
    if not isinstance(overrides, dict):
        raise ConfigError(f"{where} must be a mapping of field: value, got {overrides!r}")
    out = {}
    for key, value in overrides.items():
        name = f"{where}.{key}"
        if key not in fields:
            raise ConfigError(f"{name}: unknown field; known: {', '.join(sorted(fields))}")
        kind, default = fields[key]
        zero_ok = isinstance(default, (int, float)) and not isinstance(default, bool) and default == 0
        choices = typing.get_args(kind) if typing.get_origin(kind) is typing.Literal else None
        if choices:
            if value not in choices:
                raise ConfigError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
        elif kind is bool:
            _check_type(value, bool, name)
        elif kind is int:
            value = _coerce(value, "int", name)
            _check_int(value, name, 0 if zero_ok else 1)
        elif kind is float:
            value = _coerce(value, "float", name)
            if zero_ok:
                _check_float(value, name, ">= 0", lambda x: 0 <= x < math.inf)
            else:
                _check_float(value, name, "> 0", lambda x: 0 < x < math.inf)
        elif kind is str:
            _check_type(value, str, name)
        else:
            raise ConfigError(f"{name}: a nested config cannot be overridden ({getattr(kind, '__name__', kind)}); choose another model preset")
        out[key] = value
    return out


def _coerce(value: Any, annotation: str, where: str) -> Any:
    """YAML reads `3e-4` as a string and `1` where a float is meant: numbers become the field's type.
    Booleans never become numbers (`batch_size: true` is an error, not 1)."""
    if isinstance(value, bool):
        if annotation in ("float", "float | None", "int"):
            raise ConfigError(f"{where}: expected a number, got {str(value).lower()}")
        return value
    try:
        if annotation in ("float", "float | None") and isinstance(value, (str, int)):
            return float(value)
        if annotation == "int" and isinstance(value, (str, float)):
            number = float(value)
            if not number.is_integer():
                raise ValueError(f"{value!r} is not an integer")
            return int(number)
    except (ValueError, OverflowError) as err:
        kind = "an integer" if annotation == "int" else "a number"
        raise ConfigError(f"{where}: expected {kind}, got {value!r}") from err
    return value


def _dataset_spec(data: dict | DatasetSpec, where: str) -> DatasetSpec:
    if isinstance(data, DatasetSpec):
        return data
    types = {f.name: f.type for f in dataclasses.fields(DatasetSpec)}
    if not isinstance(data, dict) or set(data) - set(types) or not {"repo_id", "embodiment"} <= set(data):
        raise ConfigError(f"{where}: expected a mapping with repo_id, embodiment and optional {', '.join(sorted(types))}")
    data = {name: _coerce(value, types[name], f"{where}.{name}") for name, value in data.items()}
    for name in ("action_joints", "absolute_joints"):
        if data.get(name) is not None:
            if not isinstance(data[name], (list, tuple)):
                raise ConfigError(f"{where}.{name} must be a list of joint names, got {data[name]!r}")
            data[name] = tuple(data[name])
    if isinstance(data.get("action_key"), list):  # several columns, concatenated
        data["action_key"] = tuple(data["action_key"])
    return DatasetSpec(**data)


def parse_value(text: str) -> Any:
    """CLI override value: YAML scalar/list/mapping (`1e-4` and `.5` read as floats too)."""
    import yaml

    value = yaml.safe_load(text)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def apply_overrides(config: TrainConfig, overrides: list[str]) -> TrainConfig:
    """`key=value` strings; dotted keys reach into dicts and lists (`datasets.0.weight=2`)."""
    data = json.loads(json.dumps(config.to_dict()))  # tuples -> lists, so that list indices apply
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"override {item!r}: expected key=value")
        *path, last = key.split(".")
        node = data
        for part in path:
            try:
                node = node[int(part)] if isinstance(node, list) else node[part]
            except (KeyError, IndexError, ValueError, TypeError) as err:
                raise ConfigError(f"override {item!r}: no field {part!r}") from err
        if isinstance(node, dict) and not path and last not in node:
            raise ConfigError(f"override {item!r}: unknown field {last!r}")
        # a text field keeps the text as written (`name=2024`, `output_dir=1e3` are not numbers)
        value = text if _is_text_field(path, last) else parse_value(text)
        if isinstance(node, list):
            try:
                node[int(last)] = value
            except (IndexError, ValueError) as err:
                raise ConfigError(f"override {item!r}: {'.'.join(path)} has no entry {last!r} (it has {len(node)})") from err
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise ConfigError(f"override {item!r}: {'.'.join(path)} is a value ({node!r}), not a mapping or list")
    return TrainConfig.from_dict(data, source="overrides")


def _is_text_field(path: list[str], last: str) -> bool:
    """`key` of an override names a plain string field (TrainConfig, or a dataset's)."""
    if not path:
        return last in STRING_FIELDS
    if len(path) == 2 and path[0] == "datasets":
        return last in ("repo_id", "embodiment", "root", "state_key", "action_key")
    return False


def load_config(source: str, overrides: list[str] = ()) -> TrainConfig:
    """A preset name, a .yaml/.yml/.json file, or a checkpoint folder (its config.json); then overrides."""
    from morphformer.train.presets import PRESETS

    path = Path(source)
    if source in PRESETS:
        config = PRESETS[source]
    elif path.is_dir() and (path / "config.json").is_file():
        try:
            saved = json.loads((path / "config.json").read_text())["train"]
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise ConfigError(f"{path / 'config.json'}: not a checkpoint config ({type(err).__name__}: {err}); pass a preset or a config file") from None
        config = TrainConfig.from_dict(saved, str(path / "config.json"))
    elif path.is_file():
        import yaml

        try:
            if path.suffix in (".yaml", ".yml"):
                data = yaml.safe_load(path.read_text())
            else:
                data = json.loads(path.read_text())
        except yaml.MarkedYAMLError as err:
            mark = err.problem_mark
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
            raise ConfigError(f"{path}: not valid YAML ({err.problem or err.context}{where}); fix the file") from None
        except (OSError, ValueError, yaml.YAMLError) as err:
            raise ConfigError(f"{path}: cannot parse ({' '.join(str(err).split())}); fix the file") from None
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: expected a mapping of TrainConfig fields")
        base = PRESETS[data.pop("preset")] if data.get("preset") in PRESETS else TrainConfig()
        if "preset" in data:
            raise ConfigError(f"{path}: unknown preset {data['preset']!r}")
        config = TrainConfig.from_dict({**base.to_dict(), **data}, str(path))
    else:
        close = [name for name in PRESETS if source in name][:5]
        hint = f" (did you mean {', '.join(close)}?)" if close else " (`morphformer train --list` shows the presets)"
        raise ConfigError(f"config {source!r}: not a preset name or a file{hint}")
    return apply_overrides(config, list(overrides))
