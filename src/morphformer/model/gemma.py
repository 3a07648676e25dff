"""Gemma blocks: RMSNorm with (1 + w), adaRMSNorm, GeGLU MLP, RoPE, GQA projections
(docs/design/model.md, "Numerics").

A `GemmaLayer` is split in two halves around the attention: `qkv` (norm -> Q/K/V) and `finish`
(o_proj -> gated residual -> norm -> MLP -> gated residual). The attention itself is not
here: at every layer the expert stream (suffix tokens) attends over the VLM stream's cached K/V
(prefix tokens) and its own in one `scaled_dot_product_attention` ("mixture of transformers"),
see `pi05.transformer_layer`.

Sub-module names follow transformers' Gemma (`self_attn.q_proj`, `mlp.gate_proj`,
`input_layernorm`, ...) so that the checkpoint key map (`convert.py`) is a list of prefixes.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from morphformer.model.configuration import GemmaConfig

RMS_EPS = 1e-6
ROPE_THETA = 10_000.0


class RMSNorm(nn.Module):
    """Gemma RMSNorm, `rmsnorm(x) * (1 + w)`; adaptive (adaRMS) when `cond_dim` is given.

    Adaptive: a zero-initialised `Dense(cond_dim -> 3 * width)` maps the time condition to
    (scale, shift, gate): `y = rmsnorm(x) * (1 + scale) + shift`, and the caller's residual is
    `x + gate * sublayer(y)`. Plain norms return gate None (residual `x + sublayer(y)`).
    """

    def __init__(self, width: int, cond_dim: int | None = None):
        super().__init__()
        if cond_dim is None:
            self.weight = nn.Parameter(torch.zeros(width))
        else:
            self.dense = nn.Linear(cond_dim, 3 * width)
            nn.init.zeros_(self.dense.weight)
            nn.init.zeros_(self.dense.bias)

    def forward(self, x: Tensor, cond: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
        """x: [b, t, w], cond: [b, cond_dim] -> (y [b, t, w], gate [b, 1, w] | None)."""
        variance = x.float().square().mean(-1, keepdim=True)  # statistics in float32, as openpi
        normed = x * torch.rsqrt(variance + RMS_EPS)
        if cond is None:
            return (normed * (1.0 + self.weight.float())).type_as(x), None
        scale, shift, gate = self.dense(cond)[:, None].chunk(3, dim=-1)
        return (normed * (1 + scale.float()) + shift.float()).to(x.dtype), gate.to(x.dtype)


class GemmaMLP(nn.Module):
    """GeGLU: `down(gelu_tanh(gate(x)) * up(x))`."""

    def __init__(self, width: int, mlp_dim: int):
        super().__init__()
        self.gate_proj = nn.Linear(width, mlp_dim, bias=False)
        self.up_proj = nn.Linear(width, mlp_dim, bias=False)
        self.down_proj = nn.Linear(mlp_dim, width, bias=False)

    def forward(self, x: Tensor) -> Tensor:
        return self.down_proj(F.gelu(self.gate_proj(x), approximate="tanh") * self.up_proj(x))


class GemmaAttentionProjections(nn.Module):
    """Q/K/V/O projections with grouped-query attention (num_kv_heads K/V heads)."""

    def __init__(self, config: GemmaConfig):
        super().__init__()
        c = config
        self.num_heads, self.num_kv_heads, self.head_dim = c.num_heads, c.num_kv_heads, c.head_dim
        self.q_proj = nn.Linear(c.width, c.num_heads * c.head_dim, bias=False)
        self.k_proj = nn.Linear(c.width, c.num_kv_heads * c.head_dim, bias=False)
        self.v_proj = nn.Linear(c.width, c.num_kv_heads * c.head_dim, bias=False)
        self.o_proj = nn.Linear(c.num_heads * c.head_dim, c.width, bias=False)


class GemmaLayer(nn.Module):
    """One decoder layer, cut around the shared attention (see module docstring)."""

    def __init__(self, config: GemmaConfig, cond_dim: int | None = None):
        super().__init__()
        self.input_layernorm = RMSNorm(config.width, cond_dim)
        self.self_attn = GemmaAttentionProjections(config)
        self.post_attention_layernorm = RMSNorm(config.width, cond_dim)
        self.mlp = GemmaMLP(config.width, config.mlp_dim)

    def qkv(self, x: Tensor, cond: Tensor | None) -> tuple[Tensor, Tensor, Tensor, Tensor | None]:
        """x: [b, t, w] -> q [b, heads, t, hd], k, v [b, kv_heads, t, hd], gate (attention residual)."""
        h, gate = self.input_layernorm(x, cond)
        a = self.self_attn
        b, t, _ = x.shape
        q = a.q_proj(h).view(b, t, a.num_heads, a.head_dim).transpose(1, 2)
        k = a.k_proj(h).view(b, t, a.num_kv_heads, a.head_dim).transpose(1, 2)
        v = a.v_proj(h).view(b, t, a.num_kv_heads, a.head_dim).transpose(1, 2)
        return q, k, v, gate

    def finish(self, x: Tensor, attn: Tensor, gate: Tensor | None, cond: Tensor | None) -> Tensor:
        """x: [b, t, w] layer input, attn: [b, t, heads * hd] attention output -> [b, t, w]."""
        x = gated_residual(x, self.self_attn.o_proj(attn.to(x.dtype)), gate)
        h, gate = self.post_attention_layernorm(x, cond)
        return gated_residual(x, self.mlp(h), gate)


class GemmaStack(nn.Module):
    """A Gemma language model without its LM head: optional token embedding, layers, final norm.

    `cond_dim` set = the action expert (adaRMSNorm everywhere, no token embedding).
    """

    def __init__(self, config: GemmaConfig, vocab_size: int | None, cond_dim: int | None = None):
        super().__init__()
        self.width = config.width
        if vocab_size is not None:
            self.embed_tokens = nn.Embedding(vocab_size, config.width)
        self.layers = nn.ModuleList(GemmaLayer(config, cond_dim) for _ in range(config.depth))
        self.norm = RMSNorm(config.width, cond_dim)

    def embed(self, tokens: Tensor) -> Tensor:
        """tokens: [b, L] -> [b, L, w], scaled by sqrt(width) as in Gemma."""
        return self.embed_tokens(tokens) * math.sqrt(self.width)


def gated_residual(x: Tensor, y: Tensor, gate: Tensor | None) -> Tensor:
    return x + y if gate is None else x + y * gate


def rope_cos_sin(positions: Tensor, head_dim: int, dtype: torch.dtype) -> tuple[Tensor, Tensor]:
    """positions: [b, t] long -> cos, sin [b, 1, t, head_dim] (Gemma's half-split RoPE, theta 1e4)."""
    exponent = torch.arange(0, head_dim, 2, dtype=torch.int64, device=positions.device).float() / head_dim
    inv_freq = 1.0 / (ROPE_THETA**exponent)  # [hd/2]
    freqs = positions[:, :, None].float() * inv_freq  # [b, t, hd/2]
    angles = torch.cat([freqs, freqs], dim=-1)[:, None]
    return angles.cos().to(dtype), angles.sin().to(dtype)


def apply_rope(x: Tensor, cos: Tensor, sin: Tensor) -> Tensor:
    """x: [b, heads, t, hd] rotated by the angles of its positions."""
    x1, x2 = x.chunk(2, dim=-1)
    return x * cos + torch.cat([-x2, x1], dim=-1) * sin
