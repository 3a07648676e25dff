"""Topology-aware attention biases B^(l)_ij on the joint-to-joint block (paper §3, appendix "Soft-Mask").

Every family turns an `EmbodimentBatch` into one joint-level bias per layer, `[b, heads|1, J, J]`:

- `full` / `mix` (Eq. topo_mask): 0 where M_ij = 1 (i == j or an edge), `blocked_value(dtype)`
  elsewhere; `full` on every layer, `mix` (Mix-Mask) on even layers only (`mix_mask_is_hard`).
- `soft` (Eq. spd_softmask_bias): theta^(l)_{min(d(i,j), D_max)}, a table per layer (per head with
  `soft_per_head`), unreachable pairs in their own entry D_max + 1.
- `adj_v1_0`, `adj_v1_1`, `adj_v2_0` (Eq. adj_softmask_bias): (M_ij - 1) * s^(l)_ij with
  s = exp(min(theta_ij, theta_max)) per joint-index pair, exp(min(theta, theta_max)) per layer,
  or theta per layer.

Biases are indexed by joint pairs only; `Morphology.layer_biases` expands them to the KT tokens.
Pairs involving padded joints are left to the mask builder (it blocks padded keys), so every
bias here treats i == j as adjacent: a padded joint's own row stays open and SDPA never sees a
fully blocked row.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from morphformer.embodiment.core import SPD_UNREACHABLE
from morphformer.model.configuration import MorphologyConfig

# SPD "hard" / "linear" inits: far pairs start at this logit offset (docs/design/morphology.md,
# "Topology biases").
SOFT_HARD_VALUE = -3.0


def blocked_value(dtype: torch.dtype) -> float:
    """The additive value of a blocked logit: finite, and half of finfo.min so that two blocked
    terms added together (or a blocked term plus a logit) stay finite; exp() of it is exactly 0."""
    return torch.finfo(dtype).min / 2


def additive_mask(allowed: Tensor, dtype: torch.dtype) -> Tensor:
    """allowed [...] bool -> additive mask [...] in `dtype`: 0 where allowed, `blocked_value(dtype)` elsewhere."""
    zero = torch.zeros((), dtype=dtype, device=allowed.device)
    return torch.where(allowed, zero, torch.full((), blocked_value(dtype), dtype=dtype, device=allowed.device))


def mix_mask_is_hard(layer: int) -> bool:
    """Mix-Mask: does `layer` carry the hard topology mask? Even layers (0, 2, ...) do, odd ones attend
    globally. One rule for the `mix` topology and the `mix` init of the SPD table."""
    return layer % 2 == 0


def neighbourhood(adjacency: Tensor) -> Tensor:
    """adjacency [b, J, J] bool -> M_ij [b, J, J] bool with the diagonal always set (Eq. adj_indicator)."""
    eye = torch.eye(adjacency.shape[-1], dtype=torch.bool, device=adjacency.device)
    return adjacency | eye


def hard_mask_bias(adjacency: Tensor, dtype: torch.dtype) -> Tensor:
    """Eq. topo_mask: adjacency [b, J, J] -> [b, 1, J, J], 0 for neighbours, blocked elsewhere."""
    return additive_mask(neighbourhood(adjacency), dtype)[:, None]


class SpdSoftBias(nn.Module):
    """SPD Soft-Mask: a learnable table theta[l, h, d] indexed by min(d(i, j), D_max); unreachable -> D_max + 1.

    Inits: `zero`; `hard` (-3 for d >= 2 and unreachable, 0 for d <= 1); `mix` (hard on
    the Mix-Mask layers, zero on the others); `linear` (0 at d <= 1 falling linearly to -3 at D_max; unreachable -3).
    """

    def __init__(self, num_layers: int, num_heads: int, spd_max: int, init: str):
        super().__init__()
        self.spd_max = spd_max
        self.table = nn.Parameter(self.initial_table(num_layers, spd_max, init).expand(-1, num_heads, -1).clone())

    @staticmethod
    def initial_table(num_layers: int, spd_max: int, init: str) -> Tensor:
        """[num_layers, 1, spd_max + 2] initial values of theta."""
        distance = torch.arange(spd_max + 2, dtype=torch.float32)
        hard = torch.where(distance >= 2, SOFT_HARD_VALUE, 0.0)
        linear = SOFT_HARD_VALUE * ((distance - 1).clamp(min=0) / max(spd_max - 1, 1)).clamp(max=1)
        linear[-1] = SOFT_HARD_VALUE  # unreachable: as far as D_max
        per_layer = {
            "zero": lambda layer: torch.zeros_like(distance),
            "hard": lambda layer: hard,
            "mix": lambda layer: hard if mix_mask_is_hard(layer) else torch.zeros_like(distance),
            "linear": lambda layer: linear,
        }[init]
        return torch.stack([per_layer(layer) for layer in range(num_layers)])[:, None]

    def buckets(self, spd: Tensor) -> Tensor:
        """spd [b, J, J] (SPD_UNREACHABLE for no path) -> table index [b, J, J]."""
        return torch.where(spd == SPD_UNREACHABLE, self.spd_max + 1, spd.clamp(max=self.spd_max))

    def forward(self, spd: Tensor) -> Tensor:
        """spd [b, J, J] -> per-layer biases [L, b, heads|1, J, J] (float32; one gather, no loops)."""
        b, j, _ = spd.shape
        index = self.buckets(spd).reshape(-1)  # [b*J*J]
        values = self.table[:, :, index]  # [L, h, b*J*J]
        return values.reshape(*self.table.shape[:2], b, j, j).transpose(1, 2)


class AdjSoftBias(nn.Module):
    """Adj-SoftMask: B^(l)_ij = (M_ij - 1) * s^(l)_ij, i.e. -s on non-adjacent pairs, 0 on neighbours.

    `adj_v1_0`: s = exp(min(theta[l, h, i, j], theta_max)), theta per joint-index pair (i, j < max_joints);
    `adj_v1_1`: s = exp(min(theta[l, h], theta_max)); `adj_v2_0`: s = theta[l, h].
    Inits: `zero` makes the bias close to no mask, `hard` close to the hard mask:
    v1.x theta = -theta_max (s = e^-4 ~ 0.018) / +theta_max (s = e^4 ~ 55, weights x e^-55);
    v2.0 theta = 0 (exactly no mask) / exp(theta_max) (the same s ~ 55 as v1.x hard).
    """

    def __init__(self, kind: str, num_layers: int, num_heads: int, max_joints: int, theta_max: float, init: str):
        super().__init__()
        self.kind = kind
        self.theta_max = theta_max
        exponential = kind in ("adj_v1_0", "adj_v1_1")
        if init == "zero":
            start = -theta_max if exponential else 0.0
        else:
            start = theta_max if exponential else math.exp(theta_max)
        pair_dims = (max_joints, max_joints) if kind == "adj_v1_0" else (1, 1)
        self.theta = nn.Parameter(torch.full((num_layers, num_heads, *pair_dims), start))

    def strength(self, num_joints: int) -> Tensor:
        """s^(l)_ij as [L, heads|1, J|1, J|1]."""
        theta = self.theta[:, :, :num_joints, :num_joints] if self.kind == "adj_v1_0" else self.theta
        if self.kind == "adj_v2_0":
            return theta
        return theta.clamp(max=self.theta_max).exp()

    def forward(self, adjacency: Tensor) -> Tensor:
        """adjacency [b, J, J] -> per-layer biases [L, b, heads|1, J, J] (float32)."""
        if self.kind == "adj_v1_0" and adjacency.shape[-1] > self.theta.shape[-1]:
            raise ValueError(
                f"adj_v1_0 holds theta for {self.theta.shape[-1]} joints (max_joints), the batch has {adjacency.shape[-1]}"
            )
        not_adjacent = (~neighbourhood(adjacency)).to(self.theta.dtype)  # 1 - M_ij, [b, J, J]
        return -self.strength(adjacency.shape[-1])[:, None] * not_adjacent[None, :, None]


def build_topology_bias(config: MorphologyConfig, num_layers: int, num_heads: int) -> nn.Module | None:
    """The learnable bias module of a `soft` / `adj_*` config; None for `none`, `full`, `mix` (no parameters)."""
    heads = num_heads if config.soft_per_head else 1
    if config.topology == "soft":
        return SpdSoftBias(num_layers, heads, config.spd_max, config.topology_init)
    if config.topology.startswith("adj_"):
        return AdjSoftBias(
            config.topology, num_layers, heads, config.max_joints, config.adj_theta_max, config.topology_init
        )
    return None
