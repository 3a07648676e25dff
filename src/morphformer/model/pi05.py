"""pi0.5 (SPEC §1): PaliGemma prefix, Gemma action expert with adaRMSNorm, flow matching.

The sequence is [prefix: image tokens + prompt tokens | suffix: H action tokens (+ N kinematic
tokens)]. Each layer runs ONE attention over both streams: the prefix's Q/K/V come from the VLM
layer, the suffix's from the expert layer; they are concatenated, attended with that layer's own
additive mask (`masks.attention_masks`, built once per call), and split back (`joint_layer`).
Sampling caches the prefix's K/V once and recomputes only the suffix at each Euler step.

With `config.morphology.enabled` the suffix also carries the kinematic tokens of `Morphology`
(after the action tokens; RoPE positions continue after them) and the masks carry its per-layer
KT->KT biases; outputs are read from the action-token slice only. Disabled, nothing of it is
built and the model is vanilla pi0.5.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.utils.checkpoint import checkpoint

from morphformer.embodiment.core import EmbodimentBatch
from morphformer.model.configuration import Pi05Config
from morphformer.model.gemma import GemmaLayer, GemmaStack, apply_rope, rope_cos_sin
from morphformer.model.masks import attention_masks
from morphformer.model.morphology import Morphology
from morphformer.model.observation import Observation
from morphformer.model.siglip import SiglipVisionTower

KVCache = list[tuple[Tensor, Tensor]]  # per layer: prefix keys (RoPE applied), values [b, kv_heads, P, hd]


def posemb_sincos(time: Tensor, dim: int, min_period: float, max_period: float) -> Tensor:
    """time: [b] -> [b, dim]: [sin(2 pi t / p), cos(2 pi t / p)] over log-spaced periods p (float64)."""
    fraction = torch.linspace(0.0, 1.0, dim // 2, dtype=torch.float64, device=time.device)
    period = min_period * (max_period / min_period) ** fraction
    angle = (2 * torch.pi / period)[None, :] * time[:, None]
    return torch.cat([angle.sin(), angle.cos()], dim=1)


def sample_time(batch_size: int, device: torch.device) -> Tensor:
    """Flow-matching time t ~ Beta(1.5, 1) * 0.999 + 0.001, [b] float32 (openpi)."""
    beta = torch.distributions.Beta(torch.tensor(1.5), torch.tensor(1.0))
    return (beta.sample((batch_size,)) * 0.999 + 0.001).to(device)


def sdpa(q: Tensor, k: Tensor, v: Tensor, mask: Tensor) -> Tensor:
    """q [b, h, Q, hd], k/v [b, kv_h, K, hd], mask [b, h|1, Q, K] additive -> [b, Q, h * hd]."""
    out = F.scaled_dot_product_attention(q, k, v, attn_mask=mask.to(q.dtype), enable_gqa=True)
    return out.transpose(1, 2).flatten(2)


def attention(q: Tensor, k: Tensor, v: Tensor, mask: Tensor, probs: list[Tensor] | None, kt_rows: int) -> Tensor:
    """q [b, h, Q, hd], k/v [b, kv_h, K, hd], mask [b, h|1, Q, K] additive -> [b, Q, h * hd].

    kt_rows: the last kt_rows query rows are kinematic tokens, the only rows whose mask can hold a
    learned KT->KT bias (`masks.attention_masks`). `probs` (inspection only): appends
    softmax(q k^T / sqrt(hd) + mask), the probabilities SDPA uses, computed explicitly in float32
    [b, h, Q, K].
    """
    if probs is not None:
        group = q.shape[1] // k.shape[1]
        logits = q.float() @ k.float().repeat_interleave(group, dim=1).transpose(-1, -2) * q.shape[-1] ** -0.5
        probs.append(torch.softmax(logits + mask.float(), dim=-1))
    if not mask.requires_grad:
        return sdpa(q, k, v, mask)
    # A mask that requires grad sends SDPA to its unfused math path for all of [Q, K]. The rows
    # before the kinematic tokens hold constants only: detached, they take the fused kernel, and
    # only the KT rows keep the bias's gradient. Either part may be empty (the last layer reads no
    # KT row), and SDPA is not called on zero rows.
    split = q.shape[2] - kt_rows
    parts = [(q[:, :, :split], mask[:, :, :split].detach()), (q[:, :, split:], mask[:, :, split:])]
    return torch.cat([sdpa(rows, k, v, rows_mask) for rows, rows_mask in parts if rows.shape[2]], dim=1)


def joint_layer(
    layers: list[GemmaLayer],
    xs: list[Tensor],
    conds: list[Tensor | None],
    mask: Tensor,
    rope: tuple[Tensor, Tensor],
    num_kt: int,
    past_kv: tuple[Tensor, Tensor] | None = None,
    probs: list[Tensor] | None = None,
    outputs: list[slice] | None = None,
) -> tuple[list[Tensor], tuple[Tensor, Tensor]]:
    """One layer over several streams (each with its own weights) sharing one attention.

    xs[i]: [b, t_i, w_i] hidden states of stream i; rope: cos/sin of the concatenated positions;
    num_kt: the kinematic tokens are the last num_kt rows of the last stream (their mask rows hold
    the KT->KT bias, see `attention`); past_kv: cached keys/values of earlier tokens (the prefix),
    prepended to the keys; outputs: per stream, the rows `slice(start, stop)` whose new hidden
    states are needed (default all).
    The other rows only give keys and values (their queries, o_proj and MLP are skipped): at the
    last layer, the prefix and the kinematic tokens. Returns the new hidden states of those rows
    per stream and this call's (keys, values) for caching.
    """
    qkv = [layer.qkv(x, cond) for layer, x, cond in zip(layers, xs, conds)]
    q, k, v = (torch.cat([t[i] for t in qkv], dim=2) for i in range(3))
    q, k = apply_rope(q, *rope), apply_rope(k, *rope)
    new_kv = (k, v)
    if past_kv is not None:
        k, v = torch.cat([past_kv[0], k], dim=2), torch.cat([past_kv[1], v], dim=2)
    kt_rows = num_kt
    if outputs is not None:
        last = outputs[-1]  # the KT rows kept: where the last stream's slice overlaps its last num_kt rows
        kt_rows = max(0, last.stop - max(last.start, xs[-1].shape[1] - num_kt))
        starts = [sum(x.shape[1] for x in xs[:i]) for i in range(len(xs))]
        rows = [torch.arange(start + s.start, start + s.stop, device=q.device) for start, s in zip(starts, outputs)]
        rows = torch.cat(rows)
        q, mask = q[:, :, rows], mask[:, :, rows]
        xs = [x[:, s] for x, s in zip(xs, outputs)]
    outs = attention(q, k, v, mask, probs, kt_rows).split([x.shape[1] for x in xs], dim=1)
    return [layer.finish(x, o, t[3], c) for layer, x, o, t, c in zip(layers, xs, outs, qkv, conds)], new_kv


class Pi05Policy(nn.Module):
    """pi0.5 with optional morphology modules. See the module docstring for the sequence layout."""

    def __init__(self, config: Pi05Config):
        super().__init__()
        self.config = config
        expert_width, action_dim = config.expert.width, config.max_action_dim
        self.vision = SiglipVisionTower(config.vision)
        self.projector = nn.Linear(config.vision.width, config.vlm.width)
        self.vlm = GemmaStack(config.vlm, config.vocab_size)
        self.expert = GemmaStack(config.expert, vocab_size=None, cond_dim=expert_width)
        self.action_in_proj = nn.Linear(action_dim, expert_width)
        self.action_out_proj = nn.Linear(expert_width, action_dim)
        self.time_mlp_in = nn.Linear(expert_width, expert_width)
        self.time_mlp_out = nn.Linear(expert_width, expert_width)
        self.morphology = None
        if config.morphology.enabled:
            e = config.expert
            self.morphology = Morphology(config.morphology, config.horizon, e.width, e.depth, e.num_heads)

    @property
    def dtype(self) -> torch.dtype:
        return self.action_in_proj.weight.dtype

    # ---- embeddings -------------------------------------------------------------------------

    def embed_prefix(self, obs: Observation) -> tuple[Tensor, Tensor]:
        """-> prefix [b, P, w_vlm] (image tokens of each camera, then prompt tokens), valid [b, P] bool."""
        cameras = list(obs.images)
        images = torch.cat([obs.images[c] for c in cameras], dim=0)  # all cameras in one tower call
        image_tokens = self.projector(self.vision(images)).chunk(len(cameras), dim=0)
        n = image_tokens[0].shape[1]
        valid = [obs.image_masks[c][:, None].expand(-1, n) for c in cameras] + [obs.token_mask]
        prefix = torch.cat([*image_tokens, self.vlm.embed(obs.tokens).to(image_tokens[0].dtype)], dim=1)
        return prefix, torch.cat(valid, dim=1).bool()

    def time_condition(self, time: Tensor) -> Tensor:
        """time [b] -> adaRMS condition [b, w_expert] = swish(mlp_out(swish(mlp_in(sincos(t)))))."""
        c = self.config
        emb = posemb_sincos(time, c.expert.width, c.time_min_period, c.time_max_period).to(time.dtype)
        return F.silu(self.time_mlp_out(F.silu(self.time_mlp_in(emb.to(self.dtype)))))

    def embed_suffix(self, x_t: Tensor, emb: EmbodimentBatch | None) -> tuple[Tensor, Tensor | None]:
        """x_t [b, H, 32] -> suffix [b, H + N, w_expert] (actions, then kinematic tokens), kt_valid [b, N] | None."""
        actions = self.action_in_proj(x_t.to(self.dtype))
        if self.morphology is None:
            return actions, None
        if emb is None:
            raise ValueError("the morphology model needs the EmbodimentBatch of the batch")
        kt, kt_valid = self.morphology.tokens(x_t.to(self.dtype), emb)
        return torch.cat([actions, kt], dim=1), kt_valid

    def layer_masks(
        self, prefix_valid: Tensor, kt_valid: Tensor | None, emb: EmbodimentBatch | None, queries: str
    ) -> list[Tensor]:
        """Per-layer additive masks for the rows `queries` ("all" or "suffix") over [prefix | suffix]."""
        if self.morphology is None:
            biases = [None] * self.config.expert.depth
        else:
            biases = self.morphology.layer_biases(emb, self.dtype)
        attend = self.config.morphology.kt_attend_actions
        return attention_masks(prefix_valid, self.config.horizon, kt_valid, biases, attend, queries, self.dtype)

    # ---- transformer ------------------------------------------------------------------------

    def run_layers(
        self,
        stacks: list[GemmaStack],
        xs: list[Tensor],
        conds: list[Tensor | None],
        masks: list[Tensor],
        positions: Tensor,
        num_kt: int,
        cache: KVCache | None = None,
        probs: list[Tensor] | None = None,
        outputs: list[slice] | None = None,
    ) -> tuple[list[Tensor], KVCache]:
        """The layer loop over the given streams -> (final-normed outputs per stream, per-layer K/V).

        num_kt: the kinematic tokens, the last num_kt rows of the last stream (0 without them);
        outputs: per stream, the rows read from the result (default all); the last layer computes
        only those (see `joint_layer`)."""
        rope = rope_cos_sin(positions, self.config.vlm.head_dim, xs[0].dtype)
        use_checkpoint = self.config.gradient_checkpointing and self.training and torch.is_grad_enabled()
        new_cache = []
        for i, mask in enumerate(masks):
            layers = [stack.layers[i] for stack in stacks]
            past = None if cache is None else cache[i]
            keep = outputs if i == len(masks) - 1 else None
            args = (layers, xs, conds, mask, rope, num_kt, past, probs, keep)
            if use_checkpoint:
                xs, kv = checkpoint(joint_layer, *args, use_reentrant=False)
            else:
                xs, kv = joint_layer(*args)
            new_cache.append(kv)
        return [stack.norm(x, cond)[0] for stack, x, cond in zip(stacks, xs, conds)], new_cache

    def forward_velocity(
        self,
        obs: Observation,
        x_t: Tensor,
        time: Tensor,
        emb: EmbodimentBatch | None = None,
        attention_probs: list[Tensor] | None = None,
    ) -> Tensor:
        """The training forward: prefix and suffix in one pass (no cache) -> v_t [b, H, 32] float32.

        attention_probs: if a list, receives each layer's attention probabilities [b, heads, P+S, P+S].
        """
        prefix, prefix_valid = self.embed_prefix(obs)
        suffix, kt_valid = self.embed_suffix(x_t, emb)
        masks = self.layer_masks(prefix_valid, kt_valid, emb, queries="all")
        suffix_positions = prefix_valid.sum(-1, keepdim=True) + torch.arange(suffix.shape[1], device=x_t.device)
        positions = torch.cat([prefix_valid.cumsum(-1) - 1, suffix_positions], dim=1)
        cond = self.time_condition(time)
        stacks, xs, conds = [self.vlm, self.expert], [prefix, suffix.to(prefix.dtype)], [None, cond]
        read = [slice(0, 0), slice(0, self.config.horizon)]  # the action tokens only
        outputs = None if attention_probs is not None else read  # inspection keeps every row
        num_kt = suffix.shape[1] - self.config.horizon  # the kinematic tokens after the actions
        (_, out), _ = self.run_layers(
            stacks, xs, conds, masks, positions, num_kt, probs=attention_probs, outputs=outputs
        )
        return self.action_out_proj(out[:, : self.config.horizon]).float()

    # ---- flow matching ----------------------------------------------------------------------

    def compute_loss(
        self,
        obs: Observation,
        actions: Tensor,
        action_dim_mask: Tensor,
        emb: EmbodimentBatch | None = None,
        noise: Tensor | None = None,
        time: Tensor | None = None,
    ) -> Tensor:
        """actions [b, H, 32] (zero-padded), action_dim_mask [b, 32] bool -> loss [b].

        x_t = t * noise + (1 - t) * actions, target u = noise - actions; MSE averaged over the real
        action dims of each sample (`loss_over_real_dims`, LeRobot) or over all 32 (openpi).
        """
        actions = actions.float()
        noise = torch.randn_like(actions) if noise is None else noise
        time = sample_time(actions.shape[0], actions.device) if time is None else time
        t = time[:, None, None]
        x_t = t * noise + (1 - t) * actions
        error = (self.forward_velocity(obs, x_t, time, emb) - (noise - actions)).square()  # [b, H, 32]
        if not self.config.loss_over_real_dims:
            return error.mean(dim=(1, 2))
        dims = action_dim_mask.to(error.dtype)[:, None, :]
        return (error * dims).sum(dim=(1, 2)) / (dims.sum(dim=(1, 2)) * error.shape[1])

    def prefix_cache(self, obs: Observation) -> tuple[KVCache, Tensor]:
        """Runs the VLM over the prefix once -> (per-layer K/V, prefix_valid [b, P])."""
        prefix, prefix_valid = self.embed_prefix(obs)
        no_biases = [None] * self.config.vlm.depth
        masks = attention_masks(prefix_valid, 0, None, no_biases, False, "all", prefix.dtype)
        positions = prefix_valid.cumsum(-1) - 1
        _, cache = self.run_layers([self.vlm], [prefix], [None], masks, positions, 0, outputs=[slice(0, 0)])
        return cache, prefix_valid

    @torch.no_grad()
    def sample_actions(
        self, obs: Observation, emb: EmbodimentBatch | None = None, noise: Tensor | None = None, num_steps: int | None = None
    ) -> Tensor:
        """Euler integration of the velocity from t = 1 (noise) to t = 0 -> actions [b, H, 32] float32."""
        num_steps = num_steps or self.config.num_steps
        b, device = obs.batch_size, obs.tokens.device
        shape = (b, self.config.horizon, self.config.max_action_dim)
        x_t = torch.randn(shape, device=device) if noise is None else noise.float()
        cache, prefix_valid = self.prefix_cache(obs)
        dt = -1.0 / num_steps
        masks = None  # built once, at the first step (they depend on the embodiments, not on x_t)
        for step in range(num_steps):
            time = torch.full((b,), 1.0 + step * dt, dtype=torch.float32, device=device)
            suffix, kt_valid = self.embed_suffix(x_t, emb)
            masks = masks or self.layer_masks(prefix_valid, kt_valid, emb, queries="suffix")
            positions = prefix_valid.sum(-1, keepdim=True) + torch.arange(suffix.shape[1], device=device)
            cond, read = [self.time_condition(time)], [slice(0, self.config.horizon)]
            num_kt = suffix.shape[1] - self.config.horizon  # the kinematic tokens after the actions
            (out,), _ = self.run_layers([self.expert], [suffix], cond, masks, positions, num_kt, cache, outputs=read)
            x_t = x_t + dt * self.action_out_proj(out).float()
        return x_t
