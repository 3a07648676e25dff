"""Checkpoints: everything to resume training exactly, or to run the policy on a robot.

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

`load_policy(dir)` accepts a step folder or a run folder (then its latest step).
"""

from __future__ import annotations

import dataclasses
import json
import random
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import draccus
import numpy as np
import torch
from draccus.utils import flatten

from morphformer.data.actions import COMMAND_MODE, ActionSpace
from morphformer.data.normalize import EmbodimentStats, load_norm_stats, save_norm_stats
from morphformer.data.tokenizer import PromptTokenizer, load_tokenizer
from morphformer.data.transforms import PolicyTransform, collate
from morphformer.embodiment import Embodiment, EmbodimentBatch, load_embodiment
from morphformer.embodiment.core import check_action_dims
from morphformer.embodiment.serialize import embodiment_from_dict, embodiment_to_dict, same_robot
from morphformer.errors import CheckpointError, ConfigError, EmbodimentError
from morphformer.model import Pi05Config, Pi05Policy
from morphformer.model.configuration import size_of
from morphformer.train.config import MODEL_FIELDS, TrainConfig
from morphformer.train.state_io import load_state, save_state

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


def make_transform(
    config: TrainConfig,
    model_config: Pi05Config,
    tokenizer: PromptTokenizer,
    norm_stats: dict[str, EmbodimentStats],
    embodiments: Mapping[str, Embodiment],
) -> PolicyTransform:
    """The one transform of a run; camera maps and action spaces come from the datasets bound to each embodiment."""
    cameras: dict[str, dict[str, str]] = {}
    spaces: dict[str, tuple[str, tuple[str, ...] | None]] = {}
    for spec in config.datasets:
        name = embodiments[spec.embodiment].name
        if cameras.setdefault(name, dict(spec.cameras)) != dict(spec.cameras):
            raise ConfigError(
                f"datasets of embodiment {name!r} map cameras differently; give them the same cameras mapping"
            )
        if spaces.setdefault(name, (spec.action_space, spec.absolute_joints)) != (
            spec.action_space,
            spec.absolute_joints,
        ):
            raise ConfigError(
                f"datasets of embodiment {name!r} have different action spaces; one embodiment has one (action_space, absolute_joints)"
            )
    by_name = {e.name: e for e in embodiments.values()}
    return PolicyTransform(
        tokenizer=tokenizer,
        norm_stats=norm_stats,
        image_size=model_config.vision.image_size,
        image_slots=tuple(config.image_slots),
        max_token_len=model_config.max_token_len,
        max_dim=model_config.max_action_dim,
        state_bins=model_config.state_bins,
        cameras=cameras,
        action_spaces={name: ActionSpace.of(kind, by_name[name], joints) for name, (kind, joints) in spaces.items()},
        env_state_dim=model_config.env_state_dim,
        env_state_in_prompt=model_config.env_state_in_prompt,
    )


def axis_frame_of(model_config: Pi05Config) -> str:
    """The descriptor axis frame the model is trained with (`MorphologyConfig.axis_frame` where the
    model config has it; the paper's "joint" otherwise)."""
    return model_config.morphology.axis_frame


def check_fits_model(embodiments: Mapping[str, Embodiment], model_config: Pi05Config) -> None:
    """Each robot has at most as many action joints as the model has action dims."""
    size = size_of(model_config)
    check_action_dims(
        list(embodiments.values()), model_config.max_action_dim, f"model {size or 'config'!r} (max_action_dim)"
    )


def load_embodiments(config: TrainConfig) -> dict[str, Embodiment]:
    """Dataset `embodiment` field (built-in name or path) -> Embodiment, one per distinct binding,
    checked against the model's action dims."""
    model_config = config.model
    out: dict[str, Embodiment] = {}
    selections: dict[str, tuple[str, ...] | None] = {}
    for spec in config.datasets:
        if spec.embodiment not in out:
            joints = list(spec.action_joints) if spec.action_joints else None
            out[spec.embodiment] = load_embodiment(
                spec.embodiment, action_joints=joints, axis_frame=axis_frame_of(model_config)
            )
            selections[spec.embodiment] = spec.action_joints
        elif selections[spec.embodiment] != spec.action_joints:
            raise ConfigError(
                f"embodiment {spec.embodiment!r} is bound with two action_joints selections; "
                "one embodiment has one normaliser and graph: use the same selection"
            )
    names = [e.name for e in out.values()]
    if len(set(names)) != len(names):
        raise ConfigError(f"datasets bind different descriptions with the same embodiment name ({', '.join(names)})")
    check_fits_model(out, model_config)
    return out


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


def _rng_state() -> dict:
    """This process's RNG states as tensors and plain lists/ints/floats (no numpy, no pickle)."""
    kind, keys, pos, has_gauss, cached_gaussian = np.random.get_state()
    version, internal, gauss_next = random.getstate()
    return {
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
        "numpy": [str(kind), [int(k) for k in keys], int(pos), int(has_gauss), float(cached_gaussian)],
        "python": [int(version), [int(i) for i in internal], gauss_next],
    }


def set_rng_state(state: dict) -> None:
    """Restores `_rng_state()`; a malformed state is a CheckpointError (nothing is set)."""
    try:
        kind, keys, pos, has_gauss, cached_gaussian = state["numpy"]
        numpy_state = (str(kind), np.asarray(keys, dtype=np.uint32), int(pos), int(has_gauss), float(cached_gaussian))
        version, internal, gauss_next = state["python"]
        python_state = (
            int(version),
            tuple(int(i) for i in internal),
            None if gauss_next is None else float(gauss_next),
        )
        torch_state, cuda_state = state["torch"], list(state["cuda"])
        if not isinstance(torch_state, torch.Tensor) or not all(isinstance(t, torch.Tensor) for t in cuda_state):
            raise TypeError("torch RNG states are not tensors")
    except (KeyError, TypeError, ValueError, OverflowError) as err:
        raise CheckpointError(
            f"unusable RNG state in the checkpoint ({type(err).__name__}: {err}); the checkpoint is corrupt, use an earlier one"
        ) from None
    torch.set_rng_state(torch_state)
    if cuda_state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(cuda_state)
    np.random.set_state(numpy_state)
    random.setstate(python_state)


def tmp_dir_of(final: Path) -> Path:
    return final.with_name(final.name + TMP_SUFFIX)


def write_rank_state(final: Path, rank: int) -> None:
    """Every process writes its RNG state into the temporary folder (before the rank-0 rename)."""
    tmp = tmp_dir_of(final)
    tmp.mkdir(parents=True, exist_ok=True)
    save_state(_rng_state(), tmp / f"rng_state_{rank}.safetensors")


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


def saved_config(directory: Path) -> TrainConfig:
    """The complete config a checkpoint was trained with."""
    try:
        return TrainConfig.from_dict(read_meta(directory)["train"], str(Path(directory) / CONFIG_JSON))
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
    """A run resumed from `directory` must build the same model and bind the same embodiments
    (gradient checkpointing aside: the trainer chooses it per device)."""
    saved = saved_config(directory)
    saved = saved.replace(model=saved.model.replace(gradient_checkpointing=config.model.gradient_checkpointing))
    diffs = [d for name in MODEL_FIELDS for d in _differences(name, getattr(saved, name), getattr(config, name))]
    bindings = [sorted({(d.embodiment, d.action_joints) for d in c.datasets}) for c in (saved, config)]
    if bindings[0] != bindings[1]:
        diffs.append(f"embodiments: checkpoint {bindings[0]} vs config {bindings[1]}")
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


def load_training_state(directory: Path, rank: int) -> tuple[dict, dict | None]:
    """(optimizer/scheduler state, this rank's RNG state or None when the checkpoint was written by
    fewer processes). Safetensors + JSON only: nothing is unpickled, so nothing in a run folder
    handed over by someone else can run."""
    directory = Path(directory)
    read_meta(directory)  # refuses older formats
    if not (directory / TRAINING_STATE_FILE).is_file():
        raise CheckpointError(
            f"{directory}: no {TRAINING_STATE_FILE}; the checkpoint is incomplete: "
            "start a new run (a new --output) or resume from a complete checkpoint"
        )
    state = load_state(directory / TRAINING_STATE_FILE)
    if not isinstance(state, dict) or not {"optimizer", "scheduler"} <= set(state):
        raise CheckpointError(
            f"{directory / TRAINING_STATE_FILE}: unreadable training state (no optimizer/scheduler); the checkpoint is corrupt, use an earlier one"
        )
    rng_file = directory / f"rng_state_{rank}.safetensors"
    rng = load_state(rng_file) if rng_file.is_file() else None
    if rng is not None and not isinstance(rng, dict):
        raise CheckpointError(f"{rng_file}: unreadable RNG state; the checkpoint is corrupt, use an earlier one")
    return state, rng


# ---- inference ----------------------------------------------------------------------------


@dataclass
class RobotPolicy:
    """A trained policy for robots: raw observations in, action chunks in robot units out.

    obs = {"state": [J], "images": {camera: HxWx3 uint8}, "task": str} (+ "environment_state" [E] on
    the state track; the sim env's keys). The chunks are what the robot is sent, in its action space
    (`action_space`: joint velocities for a `velocity` binding, position targets otherwise).
    """

    model: Pi05Policy
    transform: PolicyTransform
    embodiments: dict[str, Embodiment]  # by Embodiment.name
    default_embodiment: str | None
    device: torch.device
    step: int

    def _embodiment(self, name: str | None) -> Embodiment:
        name = name or self.default_embodiment
        if name is None:
            raise ConfigError(f"this checkpoint drives {sorted(self.embodiments)}: pass embodiment=<one of them>")
        if name not in self.embodiments:
            raise ConfigError(
                f"embodiment {name!r} is not one this checkpoint was trained on ({', '.join(self.embodiments)})"
            )
        return self.embodiments[name]

    @torch.no_grad()
    def infer_batch(
        self,
        observations: Sequence[Mapping[str, Any]],
        embodiment: str | None = None,
        noise: torch.Tensor | None = None,
    ) -> np.ndarray:
        """b observations of one embodiment -> actions [b, H, J] float32 in robot units."""
        emb = self._embodiment(embodiment)
        items = [self.transform(dict(obs), emb.name) for obs in observations]
        batch = collate(items, EmbodimentBatch.from_embodiments([emb])).to(self.device)
        noise = None if noise is None else noise.to(self.device)
        actions = self.model.sample_actions(batch.obs, batch.emb, noise=noise)[..., : emb.num_joints]
        states = np.stack([np.asarray(obs["state"], np.float32) for obs in observations])
        return self.transform.robot_actions(actions.float().cpu().numpy(), states, emb.name)

    @property
    def reads_images(self) -> bool:
        return bool(self.transform.image_slots)

    def command_mode(self, embodiment: str | None = None) -> str:
        """What the chunks are: "velocity" (joint velocities) or "absolute" (position targets; also for `delta`)."""
        space = self.transform.action_spaces.get(self._embodiment(embodiment).name)
        return "absolute" if space is None else COMMAND_MODE[space.kind]

    def infer(self, obs: Mapping[str, Any], embodiment: str | None = None) -> np.ndarray:
        """One observation -> actions [H, J] float32 in robot units."""
        return self.infer_batch([obs], embodiment)[0]


def load_policy(
    checkpoint_dir: str | Path, device: str | torch.device = "cpu", embodiment: str | None = None, use_ema: bool = True
) -> RobotPolicy:
    """A step or run folder -> RobotPolicy (EMA weights when the checkpoint has them and `use_ema`)."""
    directory = resolve_checkpoint(Path(checkpoint_dir))
    meta = read_meta(directory)
    # Self-contained: the model is the saved config's (no preset is looked up) and the robots are
    # the resolved ones in embodiments.json (no description file is read).
    config = saved_config(directory)
    model_config = config.model.replace(gradient_checkpointing=False)
    by_key = stored_embodiments(directory)
    if set(by_key) != {spec.embodiment for spec in config.datasets}:
        raise CheckpointError(
            f"{directory / EMBODIMENTS_FILE}: holds {sorted(by_key)}, but the config binds "
            f"{sorted({spec.embodiment for spec in config.datasets})}; the checkpoint is corrupt"
        )
    check_fits_model(by_key, model_config)
    model = Pi05Policy(model_config)
    load_into(model, load_weights(directory), directory)
    if use_ema and (directory / "ema.safetensors").is_file():
        load_into(model, load_weights(directory, "ema.safetensors"), directory, strict=False)
    model.to(device).eval()
    transform = make_transform(config, model_config, load_tokenizer(directory), load_norm_stats(directory), by_key)
    embodiments = {e.name: e for e in by_key.values()}
    if embodiment is not None and embodiment not in embodiments:
        raise ConfigError(f"embodiment {embodiment!r}: checkpoint {directory} was trained on {', '.join(embodiments)}")
    default = embodiment or (next(iter(embodiments)) if len(embodiments) == 1 else None)
    return RobotPolicy(model, transform, embodiments, default, torch.device(device), int(meta["step"]))
