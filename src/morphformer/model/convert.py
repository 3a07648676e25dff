"""Checkpoint key map: LeRobot's / openpi's PyTorch pi0.5 state dict -> `Pi05Policy`.

LeRobot 0.6.1 (`PI05Policy.state_dict()`, `lerobot/pi05_base`) prefixes every key with
`model.`; openpi's PyTorch conversion writes the same keys without it. A key is first
normalised (`model.` stripped, `LEGACY_RENAMES` applied), then mapped by the first matching
prefix of `KEY_MAP`; the rest of the key (`layers.3.self_attn.q_proj.weight`, ...) is the same
on both sides because our layers use transformers' Gemma/SigLIP sub-module names.

| theirs (after normalisation)                                            | ours                        |
|-------------------------------------------------------------------------|-----------------------------|
| `paligemma_with_expert.paligemma.model.vision_tower.vision_model.embeddings.patch_embedding.`    | `vision.patch_embedding.`    |
| `paligemma_with_expert.paligemma.model.vision_tower.vision_model.embeddings.position_embedding.` | `vision.position_embedding.` |
| `paligemma_with_expert.paligemma.model.vision_tower.vision_model.encoder.layers.` | `vision.layers.`          |
| `paligemma_with_expert.paligemma.model.vision_tower.vision_model.post_layernorm.` | `vision.post_layernorm.`  |
| `paligemma_with_expert.paligemma.model.multi_modal_projector.linear.`   | `projector.`                |
| `paligemma_with_expert.paligemma.model.language_model.`                 | `vlm.`                      |
| `paligemma_with_expert.gemma_expert.model.`                             | `expert.`                   |
| `action_in_proj.`, `action_out_proj.`, `time_mlp_in.`, `time_mlp_out.`  | the same                    |

Dropped on purpose (`DISCARDED`): the PaliGemma LM head (tied to the token embedding; used as
the embedding when a checkpoint stores only the head), the expert's LM head and token embedding
(the expert never decodes or embeds tokens; LeRobot keeps the head, older exports the embedding). Keys already in our own layout (our training checkpoints) pass through.
Our `morphology.*` parameters have no counterpart: `load_pretrained` reports them as newly
initialised; any other missing or unexpected key, or a shape mismatch, is a `CheckpointError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from torch import Tensor, nn

from morphformer.errors import CheckpointError

_VISION = "paligemma_with_expert.paligemma.model.vision_tower.vision_model."
KEY_MAP: tuple[tuple[str, str], ...] = (
    (_VISION + "embeddings.patch_embedding.", "vision.patch_embedding."),
    (_VISION + "embeddings.position_embedding.", "vision.position_embedding."),
    (_VISION + "encoder.layers.", "vision.layers."),
    (_VISION + "post_layernorm.", "vision.post_layernorm."),
    ("paligemma_with_expert.paligemma.model.multi_modal_projector.linear.", "projector."),
    ("paligemma_with_expert.paligemma.model.language_model.", "vlm."),
    ("paligemma_with_expert.gemma_expert.model.", "expert."),
    ("action_in_proj.", "action_in_proj."),
    ("action_out_proj.", "action_out_proj."),
    ("time_mlp_in.", "time_mlp_in."),
    ("time_mlp_out.", "time_mlp_out."),
)

# Older layouts seen in the wild: transformers < 4.52 PaliGemma, openpi's pi0 time-MLP names.
LEGACY_RENAMES: tuple[tuple[str, str], ...] = (
    ("paligemma_with_expert.paligemma.language_model.model.", "paligemma_with_expert.paligemma.model.language_model."),
    ("paligemma_with_expert.paligemma.language_model.lm_head.", "paligemma_with_expert.paligemma.lm_head."),
    ("paligemma_with_expert.paligemma.vision_tower.", "paligemma_with_expert.paligemma.model.vision_tower."),
    (
        "paligemma_with_expert.paligemma.multi_modal_projector.",
        "paligemma_with_expert.paligemma.model.multi_modal_projector.",
    ),
    ("action_time_mlp_in.", "time_mlp_in."),
    ("action_time_mlp_out.", "time_mlp_out."),
)

VLM_LM_HEAD = "paligemma_with_expert.paligemma.lm_head.weight"
DISCARDED: dict[str, str] = {
    VLM_LM_HEAD: "tied to vlm.embed_tokens.weight",
    "paligemma_with_expert.gemma_expert.lm_head.weight": "the action expert never decodes tokens",
    "paligemma_with_expert.gemma_expert.model.embed_tokens.weight": "the action expert embeds no tokens",
}
# Our own modules with no pi0.5 counterpart (the morphology, the sim's continuous prefix tokens and
# localisation head): only our checkpoints hold them, in our keys.
OWN_MODULES = ("morphology.", "state_proj.", "env_state_proj.", "localization.", "localization_proj.")
OUR_PREFIXES = tuple(dict.fromkeys(ours.split(".")[0] + "." for _, ours in KEY_MAP)) + OWN_MODULES


@dataclass(frozen=True)
class LoadReport:
    """What `load_pretrained` did: keys loaded (ours), newly initialised (ours), dropped (theirs)."""

    loaded: tuple[str, ...]
    newly_initialised: tuple[str, ...]
    discarded: tuple[str, ...]


def normalise_key(key: str) -> str:
    key = key.removeprefix("model.")
    for old, new in LEGACY_RENAMES:
        if key.startswith(old):
            return new + key[len(old) :]
    return key


def our_key(key: str) -> str | None:
    """A LeRobot/openpi key (or one of ours) -> our key; None if it is not in the map."""
    if key.startswith(OUR_PREFIXES) and not key.startswith("model."):
        return key
    key = normalise_key(key)
    for theirs, ours in KEY_MAP:
        if key.startswith(theirs):
            return ours + key[len(theirs) :]
    return None


def lerobot_key(key: str) -> str:
    """Our key -> LeRobot's `PI05Policy` key (with its `model.` prefix); the inverse of `our_key`."""
    for theirs, ours in KEY_MAP:
        if key.startswith(ours):
            return "model." + theirs + key[len(ours) :]
    raise KeyError(f"{key} has no LeRobot counterpart")


def convert_state_dict(state_dict: dict[str, Tensor]) -> tuple[dict[str, Tensor], list[str], list[str]]:
    """-> (state dict in our keys, discarded keys, unknown keys)."""
    mapped: dict[str, Tensor] = {}
    discarded, unknown = [], []
    for key, value in state_dict.items():
        ours = our_key(key)
        if normalise_key(key) in DISCARDED:
            discarded.append(key)
        elif ours is not None:
            mapped[ours] = value
        else:
            unknown.append(key)
    head = next((v for k, v in state_dict.items() if normalise_key(k) == VLM_LM_HEAD), None)
    if "vlm.embed_tokens.weight" not in mapped and head is not None:
        mapped["vlm.embed_tokens.weight"] = head  # checkpoints that store only the tied head
    return mapped, discarded, unknown


def read_safetensors(path: str | Path) -> dict[str, Tensor]:
    """A `.safetensors` file, or a directory of them (e.g. a LeRobot `pretrained_model/`)."""
    from safetensors.torch import load_file

    path = Path(path)
    files = sorted(path.glob("*.safetensors")) if path.is_dir() else [path]
    if not files or not all(f.is_file() for f in files):
        raise CheckpointError(
            f"{path}: no .safetensors checkpoint there; pass a model.safetensors file or its directory"
        )
    state_dict: dict[str, Tensor] = {}
    for file in files:
        try:
            state_dict.update(load_file(file))
        except Exception as err:  # safetensors raises its own error types for corrupt files
            raise CheckpointError(f"{file}: not a readable safetensors file ({err})") from err
    return state_dict


def _listing(keys: list[str], limit: int = 8) -> str:
    shown = ", ".join(keys[:limit])
    return shown + (f", ... ({len(keys) - limit} more)" if len(keys) > limit else "")


def load_pretrained(model: nn.Module, checkpoint: str | Path | dict[str, Tensor]) -> LoadReport:
    """Loads a LeRobot/openpi pi0.5 checkpoint (a safetensors path or a state dict) into `model`.

    Every parameter of `model` must come from the checkpoint except `morphology.*` (reported as
    newly initialised). A model built on the `meta` device takes the checkpoint's tensors
    without copying them (nothing is allocated twice, and their dtype is kept); any other model
    copies them into its own parameters (cast to its dtype).
    """
    source = checkpoint if isinstance(checkpoint, dict) else read_safetensors(checkpoint)
    name = "the state dict" if isinstance(checkpoint, dict) else str(checkpoint)
    mapped, discarded, unknown = convert_state_dict(source)
    expected = model.state_dict()
    unknown += [k for k in mapped if k not in expected]
    if unknown:
        raise CheckpointError(f"{name}: unexpected keys (not pi0.5 weights of this model): {_listing(unknown)}")
    missing = [k for k in expected if k not in mapped and not k.startswith("morphology.")]
    if missing:
        raise CheckpointError(f"{name}: missing keys: {_listing(missing)}; is it a pi0.5 checkpoint?")
    for key, value in mapped.items():
        if tuple(value.shape) != tuple(expected[key].shape):
            raise CheckpointError(
                f"{name}: {key} has shape {tuple(value.shape)}, the model expects {tuple(expected[key].shape)}; "
                "build the model with the preset that matches the checkpoint"
            )
    on_meta = any(t.is_meta for t in expected.values())
    model.load_state_dict(mapped, strict=False, assign=on_meta)
    newly = tuple(k for k in expected if k not in mapped)
    if on_meta and newly:
        raise CheckpointError(
            f"{name}: {_listing(list(newly))} are not in the checkpoint and cannot be initialised on the "
            "meta device; build the model on a real device"
        )
    return LoadReport(loaded=tuple(mapped), newly_initialised=newly, discarded=tuple(discarded))
