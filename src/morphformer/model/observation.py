"""What the policy sees: images, the tokenised pi0.5 prompt and the continuous state inputs, as tensors
(preprocessing is data/'s)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True)
class Observation:
    """images: {camera: [b, 3, S, S] float in [-1, 1]}, image_masks: {camera: [b] bool} (False =
    missing camera), tokens: [b, L] long (the prompt with the discretised state), token_mask: [b, L] bool.
    state: [b, 32] normalised, zero-padded robot state; env_state: [b, E] normalised, zero-padded
    environment state (object and target poses). Read only by a model configured for them
    (`Pi05Config.state_token`, `env_state_dim`); pi0.5 itself sees the state in the prompt only.
    """

    images: dict[str, Tensor]
    image_masks: dict[str, Tensor]
    tokens: Tensor
    token_mask: Tensor
    state: Tensor | None = None
    env_state: Tensor | None = None

    @property
    def batch_size(self) -> int:
        return self.tokens.shape[0]

    def to(self, device: torch.device | str) -> Observation:
        return Observation(
            images={k: v.to(device) for k, v in self.images.items()},
            image_masks={k: v.to(device) for k, v in self.image_masks.items()},
            tokens=self.tokens.to(device),
            token_mask=self.token_mask.to(device),
            state=None if self.state is None else self.state.to(device),
            env_state=None if self.env_state is None else self.env_state.to(device),
        )
