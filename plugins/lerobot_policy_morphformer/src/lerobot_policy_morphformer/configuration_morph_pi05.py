"""`MorphPi05Config`: morphformer's pi0.5 as a LeRobot policy; every morphology option is a flag.

`lerobot-train --policy.type=morph_pi05 --policy.kinematic_tokens=true --policy.topology=mix
--policy.film=true --policy.embodiment=panda ...`. The morphology fields are
`morphformer.model.configuration.MorphologyConfig`'s, one for one (a test holds them equal).

A saved policy describes itself: building the policy the first time fills `resolved_model` (the
complete `Pi05Config` the flags select) and `resolved_embodiment` (the robot, resolved: joints,
graph, descriptors), and they are saved in config.json with the rest. A policy that has them is
built from them alone, so it loads after morphformer's model presets change or the robot's
description file is gone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import NormalizationMode
from lerobot.optim.optimizers import AdamWConfig
from lerobot.optim.schedulers import CosineDecayWithWarmupSchedulerConfig


@PreTrainedConfig.register_subclass("morph_pi05")
@dataclass
class MorphPi05Config(PreTrainedConfig):
    model_preset: str = "tiny"  # morphformer model size: tiny | small | pi05
    embodiment: str = "panda"  # built-in robot name or a URDF/MJCF path: the action joints, graph, descriptors
    finetune: str = "full"  # full | apft (VLM frozen: SigLIP + Gemma)
    pretrained_pi05: str = ""  # pi0.5 weights to start from (safetensors path or hub id, e.g. lerobot/pi05_base)

    # Morphology (MorphologyConfig; all off = the vanilla pi0.5 baseline).
    kinematic_tokens: bool = False
    chunks: int = 1
    encoder: str = "linear"
    aux_tokens: int = 0
    chunk_embedding: bool = True
    topology: str = "none"
    topology_init: str = "zero"
    soft_per_head: bool = False
    spd_max: int = 8
    adj_theta_max: float = 4.0
    max_joints: int = 32
    film: bool = False
    kt_attend_actions: bool = True
    kt_gate: bool = False  # the action tokens read the KT tokens through a zero-init gate (fine-tuning a base)
    # descriptor axes: "joint" (as written, the paper's) or "base" (the robot's base frame at q = 0;
    # docs/design/embodiment.md); passed on once MorphologyConfig has the field
    axis_frame: str = "joint"

    n_obs_steps: int = 1
    chunk_size: int = 16  # H
    n_action_steps: int = 16
    num_inference_steps: int = 10
    max_token_len: int = 64
    # "word": a word vocabulary of the dataset's tasks (prompt_words, saved in config.json), for
    # models trained from scratch; or the PaliGemma SentencePiece model (a tokenizer.model path or
    # a hub id such as google/paligemma-3b-pt-224), which pretrained pi0.5 weights expect.
    tokenizer: str = "word"
    prompt_words: list[str] = field(default_factory=list)  # word-tokenizer vocabulary, filled from the dataset's tasks
    # Filled when the policy is first built (see the module's docstring); once set, they are the model and the robot.
    resolved_model: dict[str, Any] = field(default_factory=dict)  # Pi05Config's fields, nested
    resolved_embodiment: dict[str, Any] = field(default_factory=dict)  # morphformer.embodiment.serialize's data

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.QUANTILES,  # pi0.5: q01/q99 -> [-1, 1]
            "ACTION": NormalizationMode.QUANTILES,
        }
    )

    optimizer_lr: float = 2.5e-5
    optimizer_betas: tuple[float, float] = (0.9, 0.95)
    optimizer_weight_decay: float = 1e-10
    optimizer_grad_clip_norm: float = 1.0
    scheduler_warmup_steps: int = 1_000
    scheduler_decay_steps: int = 30_000
    scheduler_decay_lr: float = 2.5e-6

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_action_steps > self.chunk_size:
            raise ValueError(f"n_action_steps={self.n_action_steps} is larger than chunk_size={self.chunk_size}")
        if self.finetune not in ("full", "apft"):
            raise ValueError(f"finetune must be 'full' or 'apft', got {self.finetune!r}")

    def morphology_fields(self) -> dict:
        from dataclasses import fields

        from morphformer.model.configuration import MorphologyConfig

        return {f.name: getattr(self, f.name) for f in fields(MorphologyConfig)}

    def get_optimizer_preset(self) -> AdamWConfig:
        return AdamWConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            weight_decay=self.optimizer_weight_decay,
            grad_clip_norm=self.optimizer_grad_clip_norm,
        )

    def get_scheduler_preset(self) -> CosineDecayWithWarmupSchedulerConfig:
        return CosineDecayWithWarmupSchedulerConfig(
            peak_lr=self.optimizer_lr,
            decay_lr=self.scheduler_decay_lr,
            num_warmup_steps=self.scheduler_warmup_steps,
            num_decay_steps=self.scheduler_decay_steps,
        )

    def validate_features(self) -> None:
        if not self.image_features:
            raise ValueError("morph_pi05 needs at least one camera (observation.images.*) in the dataset")
        if len(self.image_features) > 3:
            raise ValueError(f"morph_pi05 has 3 image slots; the dataset has {len(self.image_features)} cameras")

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> list[int]:
        return list(range(self.chunk_size))

    @property
    def reward_delta_indices(self) -> None:
        return None
