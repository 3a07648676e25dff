"""The paper's three mechanisms behind one module that `Pi05Policy` calls (docs/design/morphology.md).

- `tokens(x_t, emb)`: the kinematic tokens (KT + AKT, FiLM-modulated) appended after the action
  tokens; `token_valid(emb)`: which of them belong to real joints.
- `layer_biases(emb, dtype)`: the per-layer KT->KT attention bias, built once per embodiment batch
  (not per denoising step); `masks.attention_masks` writes it into the joint-to-joint block.
- `readout(emb, dtype)` (`kt_gate`): the zero-initialised per-layer, per-head gates of the action
  tokens' separate attention over the kinematic tokens, and that attention's key mask.

Build it only when `config.enabled` (kinematic tokens on); the vanilla model has none.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from morphformer.embodiment.core import EmbodimentBatch
from morphformer.model.configuration import MorphologyConfig
from morphformer.model.film import FiLM
from morphformer.model.kinematic_tokens import KinematicTokenEncoder
from morphformer.model.topology import additive_mask, build_topology_bias, hard_mask_bias, mix_mask_is_hard


class Morphology(nn.Module):
    """KT/AKT encoders (`encoder`), FiLM (`film`) and the learnable topology bias (`topology`)."""

    def __init__(self, config: MorphologyConfig, horizon: int, width: int, num_layers: int, num_heads: int):
        super().__init__()
        if not config.enabled:
            raise ValueError("Morphology needs kinematic_tokens=True; the vanilla model builds none")
        self.config = config
        self.num_layers = num_layers
        self.tokens_per_joint = config.chunks * (1 + config.aux_tokens)  # G * (1 + M)
        self.encoder = KinematicTokenEncoder(config, horizon, width)
        self.film = FiLM(width) if config.film else None
        self.topology = build_topology_bias(config, num_layers, num_heads)
        self.readout_gate = nn.Parameter(torch.zeros(num_layers, num_heads)) if config.kt_gate else None

    def num_tokens(self, num_joints: int) -> int:
        """N = J * G * (1 + M)."""
        return num_joints * self.tokens_per_joint

    def tokens(self, x_t: Tensor, emb: EmbodimentBatch) -> Tensor:
        """x_t [b, H, 32] noisy actions -> kt [b, N, width], joint-major order (`token_valid`: which are real)."""
        num_joints = emb.max_joints
        z = self.encoder(x_t, num_joints)  # [b, J, G, 1+M, d]
        if self.film is not None:
            z = self.film(z, emb.descriptors)
        return z.reshape(z.shape[0], self.num_tokens(num_joints), z.shape[-1])

    def token_valid(self, emb: EmbodimentBatch) -> Tensor:
        """[b, N] bool: which kinematic tokens belong to real joints (not padding)."""
        return emb.joint_mask.repeat_interleave(self.tokens_per_joint, dim=1)

    def readout(self, emb: EmbodimentBatch, dtype: torch.dtype) -> tuple[Tensor, Tensor] | None:
        """`kt_gate`: (gates [L, heads], additive key mask [b, 1, 1, N] of the real joints' tokens); else None."""
        if self.readout_gate is None:
            return None
        return self.readout_gate, additive_mask(self.token_valid(emb), dtype)[:, None, None]

    def joint_to_tokens(self, bias: Tensor) -> Tensor:
        """[..., J, J] joint-pair bias -> [..., N, N] over the KT tokens (each joint's tokens contiguous)."""
        *lead, j, _ = bias.shape
        t = self.tokens_per_joint
        expanded = bias[..., :, None, :, None].expand(*lead, j, t, j, t)
        return expanded.reshape(*lead, j * t, j * t)

    def layer_biases(self, emb: EmbodimentBatch, dtype: torch.dtype) -> list[Tensor | None]:
        """Per layer: additive KT->KT bias [b, heads|1, N, N] in `dtype`, None where there is none.

        Layers with the same bias share one tensor (`full`: all; `mix`: the `mix_mask_is_hard` ones), so
        the mask builder makes one mask per distinct tensor.
        """
        kind = self.config.topology
        if kind == "none":
            return [None] * self.num_layers
        if kind in ("full", "mix"):
            hard = self.joint_to_tokens(hard_mask_bias(emb.adjacency, dtype))
            return [hard if kind == "full" or mix_mask_is_hard(layer) else None for layer in range(self.num_layers)]
        graph = emb.spd if kind == "soft" else emb.adjacency
        per_layer = self.joint_to_tokens(self.topology(graph).to(dtype))  # [L, b, h, N, N]
        return list(per_layer.unbind(0))
