"""The one transform from a robot sample to model tensors (training, evaluation and the server).

A raw sample is what a LeRobot dataset row or a robot gives, in robot units:
`{"state": [J], "images": {camera: HxWx3 uint8 | [3,H,W] float in [0,1]}, "task": str}`
(+ `"environment_state": [E]`, the object and target poses, on the state track)
(+ `"actions": [H, J]` when training). `PolicyTransform` normalises state/actions with the
embodiment's quantile stats, writes the pi0.5 prompt
`"Task: {task}, State: {s0 s1 ...};\\nAction: "` (normalised state in 256 bins, real dims only,
as LeRobot's `Pi05PrepareStateTokenizerProcessorStep` / openpi's tokenizer do), tokenises and pads
it, resizes/pads images to the preset's square resolution in [-1, 1] and pads actions to 32 dims
with `action_dim_mask`. It also gives the normalised state [32] and environment state [E] as
vectors, for models that read them as continuous tokens (the CPU benchmark's state track), and
`robot_actions` turns the model's predictions back into robot commands (data/actions.py).
`collate` stacks samples of ONE embodiment into a `PolicyBatch`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F

from morphformer.data.actions import ActionSpace
from morphformer.data.dataset import IMAGE_KEY_PREFIX
from morphformer.data.normalize import EmbodimentStats
from morphformer.data.tokenizer import PromptTokenizer
from morphformer.embodiment.core import EmbodimentBatch
from morphformer.errors import ConfigError, DatasetMismatchError
from morphformer.model.observation import Observation


@functools.cache
def _bin_edges(bins: int) -> np.ndarray:
    return np.linspace(-1.0, 1.0, bins + 1)[:-1]


def discretize_state(state_norm: np.ndarray, bins: int = 256) -> np.ndarray:
    """[..., J] in [-1, 1] -> [..., J] int bins 0..bins-1 (openpi's `np.digitize` binning; clipped first)."""
    return np.digitize(np.clip(state_norm, -1.0, 1.0), bins=_bin_edges(bins)) - 1


def build_prompt(task: str, state_norm: np.ndarray, bins: int = 256, env_state_norm: np.ndarray | None = None) -> str:
    """The pi0.5 prompt; `state_norm`: [J] normalised state of the real dims only. `env_state_norm`
    [E] (the state track's prompt option) is discretised the same way into an `Env:` field."""
    cleaned = task.strip().replace("_", " ").replace("\n", " ")
    state_str = " ".join(map(str, discretize_state(np.asarray(state_norm), bins)))
    env_str = (
        ""
        if env_state_norm is None
        else ", Env: " + " ".join(map(str, discretize_state(np.asarray(env_state_norm), bins)))
    )
    return f"Task: {cleaned}, State: {state_str}{env_str};\nAction: "


def resize_with_pad(image: np.ndarray | torch.Tensor, size: int) -> torch.Tensor:
    """HxWx3 uint8 or [3,H,W] float in [0, 1] -> [3, size, size] float in [-1, 1].

    Keeps the aspect ratio (bilinear), pads the short side symmetrically with black, like openpi.
    """
    if isinstance(image, np.ndarray):
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[-1] != 3:
            raise DatasetMismatchError(f"image of shape {image.shape} and dtype {image.dtype}: expected HxWx3 uint8")
        image = torch.from_numpy(np.ascontiguousarray(image)).permute(2, 0, 1).float() / 255.0
    image = image.float()
    _, h, w = image.shape
    if (h, w) != (size, size):
        scale = size / max(h, w)
        new_h, new_w = max(1, round(h * scale)), max(1, round(w * scale))
        image = F.interpolate(image[None], size=(new_h, new_w), mode="bilinear", align_corners=False, antialias=True)[0]
        pad_h, pad_w = size - new_h, size - new_w
        image = F.pad(image, (pad_w // 2, pad_w - pad_w // 2, pad_h // 2, pad_h - pad_h // 2), value=0.0)
    return image.clamp(0.0, 1.0) * 2.0 - 1.0


@dataclass(frozen=True)
class PolicyBatch:
    """One embodiment's mini-batch, as the model consumes it.

    actions: [b, H, 32] normalised, zero-padded; action_dim_mask: [b, 32] bool (real dims).
    sample_ids: where each sample came from (for error messages), e.g. "panda_pick[123]".
    """

    obs: Observation
    actions: torch.Tensor | None
    action_dim_mask: torch.Tensor
    emb: EmbodimentBatch
    sample_ids: tuple[str, ...] = ()

    def to(self, device: torch.device | str) -> PolicyBatch:
        actions = None if self.actions is None else self.actions.to(device)
        return PolicyBatch(
            self.obs.to(device), actions, self.action_dim_mask.to(device), self.emb.to(device), self.sample_ids
        )


@dataclass(frozen=True)
class PolicyTransform:
    """Raw sample -> per-sample tensors. `cameras` maps camera names to image slots (default: same name)."""

    tokenizer: PromptTokenizer
    norm_stats: dict[str, EmbodimentStats]
    image_size: int
    image_slots: tuple[str, ...]
    max_token_len: int
    max_dim: int = 32
    state_bins: int = 256
    cameras: dict[str, dict[str, str]] = field(default_factory=dict)  # embodiment -> {camera: slot}
    action_spaces: dict[str, ActionSpace] = field(default_factory=dict)  # embodiment -> its actions (absent: absolute)
    env_state_dim: int = 0  # E of the model's environment-state token (0: none)
    env_state_in_prompt: bool = False  # the environment state discretised into the prompt instead
    localization_dim: int = 0  # E of the model's localisation target: the environment state, where a sample has one

    def slot_of(self, embodiment: str, camera: str) -> str | None:
        """The image slot of a camera (`scene` or `observation.images.scene`); None = not used.
        With a mapping for the embodiment only mapped cameras are used; without, same-named slots."""
        camera = camera.removeprefix(IMAGE_KEY_PREFIX)
        mapping = self.cameras.get(embodiment)
        slot = mapping.get(camera) if mapping else camera
        return slot if slot in self.image_slots else None

    def __call__(self, sample: dict, embodiment: str) -> dict:
        if embodiment not in self.norm_stats:
            raise ConfigError(
                f"no normalisation statistics for embodiment {embodiment!r}; have {sorted(self.norm_stats)}"
            )
        stats = self.norm_stats[embodiment]
        state = np.asarray(sample["state"], np.float64)
        if state.shape != (stats.state.dim,):
            raise DatasetMismatchError(
                f"state of shape {state.shape} for embodiment {embodiment!r}: expected ({stats.state.dim},)"
            )
        out = {"images": {}, "image_masks": {}}
        for camera, image in sample.get("images", {}).items():
            slot = self.slot_of(embodiment, camera)
            if slot is not None:
                out["images"][slot] = resize_with_pad(image, self.image_size)
                out["image_masks"][slot] = torch.tensor(True)
        for slot in self.image_slots:  # absent cameras: a black image, masked out of attention
            if slot not in out["images"]:
                out["images"][slot] = torch.full((3, self.image_size, self.image_size), -1.0)
                out["image_masks"][slot] = torch.tensor(False)
        state_norm = stats.state.normalize(state)
        out["state"] = _zero_padded(state_norm, self.max_dim)
        env_norm = self._env_state(sample, embodiment, stats)
        if env_norm is not None and (self.env_state_dim or self.localization_dim):
            out["env_state"] = _zero_padded(env_norm, self.env_state_dim or self.localization_dim)
        prompt_env = env_norm if self.env_state_in_prompt else None
        ids = self.tokenizer.encode(build_prompt(sample["task"], state_norm, self.state_bins, prompt_env))
        if len(ids) > self.max_token_len:
            raise ConfigError(
                f"the prompt of embodiment {embodiment!r} is {len(ids)} tokens, more than max_token_len="
                f"{self.max_token_len}; raise it (e.g. model.max_token_len={len(ids)})"
            )
        tokens = torch.full((self.max_token_len,), self.tokenizer.pad_id, dtype=torch.long)
        tokens[: len(ids)] = torch.tensor(ids)
        out["tokens"] = tokens
        out["token_mask"] = torch.arange(self.max_token_len) < len(ids)
        num_dims = stats.action.dim
        out["action_dim_mask"] = torch.arange(self.max_dim) < num_dims
        if "actions" in sample:
            actions = np.asarray(sample["actions"], np.float64)
            if actions.ndim != 2 or actions.shape[1] != num_dims:
                raise DatasetMismatchError(
                    f"actions of shape {actions.shape} for embodiment {embodiment!r}: expected [H, {num_dims}]"
                )
            padded = torch.zeros(actions.shape[0], self.max_dim)
            padded[:, :num_dims] = torch.from_numpy(stats.action.normalize(actions))
            out["actions"] = padded
        return out

    def _env_state(self, sample: dict, embodiment: str, stats: EmbodimentStats) -> np.ndarray | None:
        """[E] normalised environment state, or None when the model uses none. A localisation
        target only (`localization_dim`) may be absent: inference needs none."""
        reads = self.env_state_dim or self.env_state_in_prompt
        width = self.env_state_dim or self.localization_dim
        if not (reads or width):
            return None
        if sample.get("environment_state") is None or stats.env_state is None:
            if not reads:
                return None
            raise DatasetMismatchError(
                f"the model reads the environment state (object and target poses) but the sample of {embodiment!r} has "
                "none; bind its datasets with env_state_key=observation.environment_state (at inference: give the "
                "observation an 'environment_state'; over `morphformer serve`: 'observation/environment_state')"
            )
        env = np.asarray(sample["environment_state"], np.float64).reshape(-1)
        if env.shape != (stats.env_state.dim,) or (width and env.shape[0] > width):
            field = "env_state_dim" if self.env_state_dim else "localization_dim"
            raise DatasetMismatchError(
                f"environment state of shape {env.shape} for embodiment {embodiment!r}: expected ({stats.env_state.dim},)"
                + (f", at most the model's {field}={width}" if width else "")
            )
        return stats.env_state.normalize(env)

    def robot_actions(self, actions_norm: np.ndarray, states: np.ndarray, embodiment: str) -> np.ndarray:
        """The model's normalised predictions [b, H, J] for observations with states [b, J] -> robot commands [b, H, J]."""
        actions = self.norm_stats[embodiment].action.unnormalize(actions_norm)
        space = self.action_spaces.get(embodiment)
        return actions if space is None else space.to_robot(actions, np.asarray(states, np.float32))


def _zero_padded(vector: np.ndarray, width: int) -> torch.Tensor:
    """[D] -> [width] float32, zeros after the D real values."""
    out = torch.zeros(width)
    out[: len(vector)] = torch.from_numpy(np.asarray(vector, np.float32))
    return out


def random_shift(images: torch.Tensor, pad: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """images [b, 3, S, S] -> each padded by `pad` pixels (edges replicated) and cropped back to S x S
    at its own random offset in [0, 2 pad] (DrQ's augmentation)."""
    size = images.shape[-1]
    padded = F.pad(images, (pad, pad, pad, pad), mode="replicate")
    offsets = torch.randint(0, 2 * pad + 1, (images.shape[0], 2), generator=generator).tolist()
    return torch.stack([p[:, y : y + size, x : x + size] for p, (y, x) in zip(padded, offsets, strict=True)])


def collate(items: list[dict], emb: EmbodimentBatch, sample_ids: tuple[str, ...] = ()) -> PolicyBatch:
    """Per-sample dicts of one embodiment (`emb` of batch size 1) -> a `PolicyBatch`. The prompts are
    cut to the batch's longest: padding is masked out of attention anyway, and on the state track it
    was most of the prefix (a sim prompt is 27 of max_token_len=64 tokens)."""
    slots = list(items[0]["images"])
    token_mask = torch.stack([it["token_mask"] for it in items])
    width = max(int(token_mask.sum(1).max()), 1)
    obs = Observation(
        images={s: torch.stack([it["images"][s] for it in items]) for s in slots},
        image_masks={s: torch.stack([it["image_masks"][s] for it in items]) for s in slots},
        tokens=torch.stack([it["tokens"] for it in items])[:, :width],
        token_mask=token_mask[:, :width],
        state=torch.stack([it["state"] for it in items]),
        env_state=torch.stack([it["env_state"] for it in items]) if "env_state" in items[0] else None,
    )
    actions = torch.stack([it["actions"] for it in items]) if "actions" in items[0] else None
    mask = torch.stack([it["action_dim_mask"] for it in items])
    return PolicyBatch(obs, actions, mask, emb.repeat(len(items)), sample_ids)
