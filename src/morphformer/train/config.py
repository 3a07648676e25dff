"""`TrainConfig`: everything a training run depends on, as one frozen dataclass.

Loaded from a preset name (`train/presets.py`), a YAML/JSON file, or a saved checkpoint's
`config.json`; then `key=value` overrides (dotted for nested fields: `model_overrides.horizon=32`, `morphology_overrides.chunks=4`,
`datasets.0.root=data/panda`). Optimiser defaults are openpi's pi0.5 fine-tuning ones
(AdamW b=(0.9, 0.95), eps 1e-8, wd 1e-10, peak lr 2.5e-5, cosine to 2.5e-6, clip 1.0).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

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
        if self.finetune not in ("apft", "full"):
            raise ConfigError(f"finetune must be 'apft' or 'full', got {self.finetune!r}")
        for name in ("batch_size", "steps", "save_interval", "log_interval"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        if any(d.weight <= 0 for d in self.datasets):
            raise ConfigError("every dataset weight must be > 0")
        if self.mixed_precision not in ("auto", "bf16", "no"):
            raise ConfigError(f"mixed_precision must be 'auto', 'bf16' or 'no', got {self.mixed_precision!r}")
        if self.lr <= 0 or self.min_lr < 0:
            raise ConfigError(f"lr must be > 0 and min_lr >= 0, got lr={self.lr}, min_lr={self.min_lr}")
        if self.warmup_steps < 0:
            raise ConfigError(f"warmup_steps must be >= 0, got {self.warmup_steps}")
        if self.ema_decay is not None and not 0 < self.ema_decay < 1:
            raise ConfigError(f"ema_decay must be in (0, 1) or null, got {self.ema_decay}")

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
        except TypeError as err:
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
            data["datasets"] = tuple(_dataset_spec(d, f"{source}: datasets[{i}]") for i, d in enumerate(data["datasets"]))
        for name in ("image_slots", "betas"):
            if name in data:
                data[name] = tuple(data[name])
        return cls(**data)


def _coerce(value: Any, annotation: str, where: str) -> Any:
    """YAML reads `3e-4` as a string and `1` where a float is meant: numbers become the field's type."""
    try:
        if annotation in ("float", "float | None") and isinstance(value, (str, int)) and not isinstance(value, bool):
            return float(value)
        if annotation == "int" and isinstance(value, (str, float)) and not isinstance(value, bool):
            number = float(value)
            if not number.is_integer():
                raise ValueError(f"{value!r} is not an integer")
            return int(number)
    except ValueError as err:
        raise ConfigError(f"{where}: expected a number, got {value!r}") from err
    return value


def _dataset_spec(data: dict | DatasetSpec, where: str) -> DatasetSpec:
    if isinstance(data, DatasetSpec):
        return data
    known = {f.name for f in dataclasses.fields(DatasetSpec)}
    if not isinstance(data, dict) or set(data) - known or not {"repo_id", "embodiment"} <= set(data):
        raise ConfigError(f"{where}: expected a mapping with repo_id, embodiment and optional {', '.join(sorted(known))}")
    data = dict(data)
    for name in ("action_joints", "absolute_joints", "action_key"):
        if isinstance(data.get(name), list):
            data[name] = tuple(data[name])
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
            except (KeyError, IndexError, ValueError) as err:
                raise ConfigError(f"override {item!r}: no field {part!r}") from err
        if isinstance(node, dict) and not path and last not in node:
            raise ConfigError(f"override {item!r}: unknown field {last!r}")
        value = parse_value(text)
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return TrainConfig.from_dict(data, source="overrides")


def load_config(source: str, overrides: list[str] = ()) -> TrainConfig:
    """A preset name, a .yaml/.yml/.json file, or a checkpoint folder (its config.json); then overrides."""
    from morphformer.train.presets import PRESETS

    path = Path(source)
    if source in PRESETS:
        config = PRESETS[source]
    elif path.is_dir() and (path / "config.json").is_file():
        config = TrainConfig.from_dict(json.loads((path / "config.json").read_text())["train"], str(path / "config.json"))
    elif path.is_file():
        try:
            if path.suffix in (".yaml", ".yml"):
                import yaml

                data = yaml.safe_load(path.read_text())
            else:
                data = json.loads(path.read_text())
        except (OSError, ValueError) as err:
            raise ConfigError(f"{path}: cannot parse ({err})") from err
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
