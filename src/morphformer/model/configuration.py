"""Model configs as frozen dataclasses: pi0.5 shapes (docs/design/model.md) and the morphology switches
(docs/design/morphology.md).

`PRESETS` holds the model sizes (same code path, only numbers differ); `MORPHOLOGY_VARIANTS`
holds the paper's model variants (Table 3 rows). A full config is `preset` x `variant`. Each
config checks its own fields' types and ranges when built (`check_fields`), so a value from a
config file or the command line fails where it is given, not inside the model.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from dataclasses import dataclass, field
from typing import Any, Literal

from morphformer.errors import ConfigError

TopologyKind = Literal["none", "full", "mix", "soft", "adj_v1_0", "adj_v1_1", "adj_v2_0"]
TopologyInit = Literal["zero", "hard", "mix", "linear"]
EncoderKind = Literal["linear", "lin_swiglu_lin"]


@functools.cache
def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def check_fields(config: Any, zero_ok: tuple[str, ...] = ()) -> None:
    """Types and ranges of a config's scalar fields: bools are bools; ints are integers >= 1 (>= 0
    for `zero_ok`); floats finite and > 0 (>= 0 for `zero_ok`); Literal fields one of their choices."""
    for f in dataclasses.fields(config):
        kind, value, low = _field_types(type(config))[f.name], getattr(config, f.name), 0 if f.name in zero_ok else 1
        choices = typing.get_args(kind) if typing.get_origin(kind) is Literal else ()
        if choices and value not in choices:
            raise ConfigError(f"{f.name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
        if kind is bool and not isinstance(value, bool):
            raise ConfigError(f"{f.name} must be true or false, got {value!r}")
        if kind is int and (isinstance(value, bool) or not isinstance(value, int) or value < low):
            raise ConfigError(f"{f.name} must be an integer >= {low}, got {value!r}")
        if kind is float and (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or not (value >= 0 if low == 0 else value > 0)
        ):
            raise ConfigError(f"{f.name} must be a finite number {'>=' if low == 0 else '>'} 0, got {value!r}")


@dataclass(frozen=True)
class GemmaConfig:
    """One Gemma stack (the VLM's language model or the action expert)."""

    width: int
    depth: int
    mlp_dim: int
    num_heads: int
    num_kv_heads: int
    head_dim: int

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class SiglipConfig:
    """SigLIP vision tower; tokens per image = (image_size / patch_size) ** 2."""

    image_size: int
    patch_size: int
    width: int
    depth: int
    mlp_dim: int
    num_heads: int

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class MorphologyConfig:
    """The paper's three mechanisms. All off = the vanilla pi0.5 baseline, numerically."""

    kinematic_tokens: bool = False
    chunks: int = 1  # G, temporal chunks per joint; horizon % chunks == 0
    encoder: EncoderKind = "linear"
    aux_tokens: int = 0  # M, auxiliary kinematic tokens per kinematic token
    chunk_embedding: bool = True  # learned per-chunk embedding added to KT tokens (G > 1; docs/design/morphology.md)
    topology: TopologyKind = "none"
    topology_init: TopologyInit = "zero"
    soft_per_head: bool = False
    spd_max: int = 8  # D_max: distances above it share one table entry
    adj_theta_max: float = 4.0  # theta_max of Adj-SoftMask v1.x
    max_joints: int = 32  # size of adj_v1_0's per-joint-pair theta table (one joint per action dim)
    film: bool = False
    kt_attend_actions: bool = True  # KT tokens see the action tokens (the pi0.5 suffix block)
    # The action tokens read the kinematic tokens through a second attention over the KT keys alone,
    # scaled by a zero-initialised gate per layer and head (LLaMA-Adapter's zero-init attention),
    # instead of inside their one softmax: a model fine-tuned from a base then starts as exactly the
    # base (docs/design/morphology.md, "Starting from a base"). False: the paper's one softmax.
    kt_gate: bool = False
    # FiLM descriptors' joint axes: in each joint's own frame (the paper's), or in the robot's base
    # frame at the zero configuration (the same physical robot gives the same descriptors whatever
    # its file's frame conventions; docs/design/embodiment.md)
    axis_frame: Literal["joint", "base"] = "joint"

    def __post_init__(self) -> None:
        check_fields(self, zero_ok=("aux_tokens",))
        uses_tokens = self.topology != "none" or self.film or self.aux_tokens > 0
        if uses_tokens and not self.kinematic_tokens:
            raise ConfigError("topology, film and aux_tokens act on kinematic tokens: set kinematic_tokens=True")
        if self.chunks not in (1, 2, 4, 8, 16):
            raise ConfigError(f"chunks must be one of 1, 2, 4, 8, 16, got {self.chunks}")
        if self.topology_init in ("mix", "linear") and self.topology != "soft":
            raise ConfigError(f"topology_init={self.topology_init!r} applies to topology='soft' only")
        if self.kt_gate and not self.kinematic_tokens:
            raise ConfigError(
                "kt_gate gates the action tokens' view of the kinematic tokens: set kinematic_tokens=True"
            )
        if self.soft_per_head and self.topology not in ("soft", "adj_v1_0", "adj_v1_1", "adj_v2_0"):
            raise ConfigError("soft_per_head applies to the learned biases (topology='soft' or 'adj_*') only")

    @property
    def enabled(self) -> bool:
        return self.kinematic_tokens


@dataclass(frozen=True)
class Pi05Config:
    """pi0.5: PaliGemma (SigLIP + Gemma) prefix, Gemma action expert, flow matching."""

    vision: SiglipConfig
    vlm: GemmaConfig
    expert: GemmaConfig
    vocab_size: int = 257_152
    max_token_len: int = 200
    horizon: int = 50  # H, action chunk length
    max_action_dim: int = 32
    max_state_dim: int = 32
    state_bins: int = 256
    num_steps: int = 10  # Euler steps at sampling time
    time_min_period: float = 4e-3
    time_max_period: float = 4.0
    # False (openpi, the default): the loss averages over all 32 dims, the padded ones with target 0, so
    # their velocity is trained and sampling keeps them where training put them. True: LeRobot's
    # average over the real dims only (parity); the padded dims then drift while sampling.
    loss_over_real_dims: bool = False
    # Continuous prefix tokens for policies trained from scratch (the CPU benchmark's state track;
    # docs/design/learning.md). pi0.5 as published has neither: 0 / False.
    env_state_dim: int = 0  # E > 0: the environment state [E] (object and target poses) as one prefix token
    state_token: bool = False  # the normalised robot state [32] as one prefix token (besides the prompt)
    env_state_in_prompt: bool = False  # the environment state discretised into the prompt (`Env: ...`) instead
    # E > 0: co-train a head that predicts the normalised environment state [E] from the image tokens
    # (object localisation, as PaliGemma is pretrained on; the rgb track's stand-in for a pretrained
    # vision tower). A training target only: the policy never reads the environment state.
    localization_dim: int = 0
    localization_weight: float = 1.0  # its MSE's weight beside the flow-matching loss
    # [E] weights of the MSE's dims (a weighted mean; () = all 1): e.g. 1 on the objects' and targets'
    # xy and 0 on z and orientation, the targets `morphformer pretrain-vision` trains the tower on.
    localization_dim_weights: tuple[float, ...] = ()
    # True: the head's prediction, gradient stopped, also becomes one prefix token after the image
    # tokens (a ContinuousToken, as env_state_dim's), so the policy reads the positions the head finds
    # in the same form as the state track reads the true ones; at evaluation it needs no env state.
    localization_token: bool = False
    gradient_checkpointing: bool = False  # recompute each layer in backward (GPU training of full size)
    morphology: MorphologyConfig = field(default_factory=MorphologyConfig)

    def __post_init__(self) -> None:
        check_fields(self, zero_ok=("env_state_dim", "localization_dim"))
        if isinstance(self.localization_dim_weights, list):  # from YAML or Python callers
            object.__setattr__(self, "localization_dim_weights", tuple(self.localization_dim_weights))
        self._check_localization_dim_weights()
        for name, kind in (
            ("vision", SiglipConfig),
            ("vlm", GemmaConfig),
            ("expert", GemmaConfig),
            ("morphology", MorphologyConfig),
        ):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if (self.vlm.depth, self.vlm.num_heads, self.vlm.num_kv_heads, self.vlm.head_dim) != (
            self.expert.depth,
            self.expert.num_heads,
            self.expert.num_kv_heads,
            self.expert.head_dim,
        ):
            raise ConfigError(
                "VLM and action expert must share depth, heads, kv heads and head_dim (one attention per layer)"
            )
        if self.env_state_dim and self.env_state_in_prompt:
            raise ConfigError("the environment state goes in one way: env_state_dim (a token) or env_state_in_prompt")
        if self.localization_dim and (self.env_state_dim or self.env_state_in_prompt):
            raise ConfigError(
                "localization_dim trains the image tokens to predict the environment state; a model that also "
                "reads it (env_state_dim or env_state_in_prompt) would be handed the answer"
            )
        if self.localization_token and not self.localization_dim:
            raise ConfigError("localization_token feeds the localisation head's prediction: set localization_dim > 0")
        if self.horizon % self.morphology.chunks:
            raise ConfigError(f"horizon {self.horizon} is not divisible by chunks {self.morphology.chunks}")

    def _check_localization_dim_weights(self) -> None:
        weights = self.localization_dim_weights
        if not weights:
            return
        if len(weights) != self.localization_dim:
            raise ConfigError(
                f"localization_dim_weights has {len(weights)} entries but localization_dim is {self.localization_dim}: "
                "give one weight per predicted dim, or [] for all 1"
            )
        if not all(
            isinstance(w, (int, float)) and not isinstance(w, bool) and math.isfinite(w) and w >= 0 for w in weights
        ) or not sum(weights):
            raise ConfigError(f"localization_dim_weights must be finite numbers >= 0, not all 0; got {list(weights)}")

    def replace(self, **changes) -> Pi05Config:
        return dataclasses.replace(self, **changes)

    @property
    def image_tokens(self) -> int:
        return (self.vision.image_size // self.vision.patch_size) ** 2


PRESETS: dict[str, Pi05Config] = {
    # openpi / LeRobot pi0.5: SigLIP So400m/14 @ 224, Gemma 2B, Gemma 300M expert.
    "pi05": Pi05Config(
        vision=SiglipConfig(image_size=224, patch_size=14, width=1152, depth=27, mlp_dim=4304, num_heads=16),
        vlm=GemmaConfig(width=2048, depth=18, mlp_dim=16_384, num_heads=8, num_kv_heads=1, head_dim=256),
        expert=GemmaConfig(width=1024, depth=18, mlp_dim=4096, num_heads=8, num_kv_heads=1, head_dim=256),
    ),
    # The parity test's LeRobot 0.6.1 PI05Policy (tests/model/test_parity_lerobot.py): LeRobot's
    # real variants cannot be shrunk (its projector is fixed at 2048 outputs, so the VLM must be
    # 2048 wide; 8 heads and the 257,152 vocabulary are fixed) and gemma_2b + So400m needs ~14 GB,
    # so the test patches LeRobot's variant table to these depths/widths. Same code path as pi05.
    "lerobot_parity": Pi05Config(
        vision=SiglipConfig(image_size=28, patch_size=14, width=1152, depth=2, mlp_dim=4304, num_heads=16),
        vlm=GemmaConfig(width=2048, depth=2, mlp_dim=1024, num_heads=8, num_kv_heads=1, head_dim=256),
        expert=GemmaConfig(width=256, depth=2, mlp_dim=1024, num_heads=8, num_kv_heads=1, head_dim=256),
        horizon=8,
        loss_over_real_dims=True,  # LeRobot's loss
    ),
    # Trains on a laptop CPU: same code path, small numbers.
    "tiny": Pi05Config(
        vision=SiglipConfig(image_size=32, patch_size=8, width=64, depth=2, mlp_dim=128, num_heads=2),
        vlm=GemmaConfig(width=64, depth=4, mlp_dim=128, num_heads=4, num_kv_heads=1, head_dim=16),
        expert=GemmaConfig(width=64, depth=4, mlp_dim=128, num_heads=4, num_kv_heads=1, head_dim=16),
        vocab_size=512,
        max_token_len=64,
        horizon=16,
    ),
    # The CPU benchmark's default: still minutes to train, enough capacity for the sim tasks.
    "small": Pi05Config(
        vision=SiglipConfig(image_size=64, patch_size=8, width=128, depth=4, mlp_dim=256, num_heads=4),
        vlm=GemmaConfig(width=128, depth=6, mlp_dim=256, num_heads=4, num_kv_heads=1, head_dim=32),
        expert=GemmaConfig(width=128, depth=6, mlp_dim=256, num_heads=4, num_kv_heads=1, head_dim=32),
        vocab_size=1024,
        max_token_len=64,
        horizon=16,
    ),
}

# The paper's model variants (Table 3 and appendix). Names are what CLI flags and tables use.
MORPHOLOGY_VARIANTS: dict[str, MorphologyConfig] = {
    "baseline": MorphologyConfig(),
    "kt": MorphologyConfig(kinematic_tokens=True),
    "kt_full": MorphologyConfig(kinematic_tokens=True, topology="full"),
    "kt_mix": MorphologyConfig(kinematic_tokens=True, topology="mix"),
    "kt_soft": MorphologyConfig(kinematic_tokens=True, topology="soft", topology_init="hard"),
    "kt_film": MorphologyConfig(kinematic_tokens=True, film=True),
    "kt_mix_film": MorphologyConfig(kinematic_tokens=True, topology="mix", film=True),
    "kt_mix_film_akt": MorphologyConfig(kinematic_tokens=True, topology="mix", film=True, aux_tokens=1),
}


def get_config(preset: str, variant: str = "baseline", **overrides) -> Pi05Config:
    """`preset` x `variant`, with field overrides (e.g. horizon=32)."""
    if preset not in PRESETS:
        raise ConfigError(f"unknown model preset {preset!r}; choose from {', '.join(PRESETS)}")
    if variant not in MORPHOLOGY_VARIANTS:
        raise ConfigError(f"unknown model variant {variant!r}; choose from {', '.join(MORPHOLOGY_VARIANTS)}")
    return PRESETS[preset].replace(morphology=MORPHOLOGY_VARIANTS[variant], **overrides)


def variant_of(morphology: MorphologyConfig) -> str | None:
    """The name of the paper's variant with exactly this morphology (None for another one, e.g. G = 4)."""
    return next((name for name, m in MORPHOLOGY_VARIANTS.items() if m == morphology), None)


def size_of(config: Pi05Config) -> str | None:
    """The name of the model preset with these vision, VLM and expert shapes (None for another size)."""
    shapes = (config.vision, config.vlm, config.expert)
    return next((name for name, p in PRESETS.items() if (p.vision, p.vlm, p.expert) == shapes), None)
