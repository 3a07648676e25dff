"""pi0.5 (docs/design/model.md): PaliGemma prefix, Gemma action expert with adaRMSNorm, flow matching.

The sequence is [prefix: image tokens + prompt tokens | suffix: H action tokens (+ N kinematic
tokens)]. At each layer the suffix (expert weights) attends over [prefix | suffix] with that
layer's own additive mask (`masks.attention_masks`, built once per call); the prefix (VLM weights)
attends to itself only (`masks.prefix_mask`). So the prefix runs first, as its own pass over the VLM, and keeps each
layer's K/V (`prefix_cache`); the suffix pass reads them (`velocity`). Training and sampling share
both passes: a training forward is one of each, sampling one prefix pass and an Euler step per
suffix pass. This is pi0.5's one attention per layer over both streams, minus the block that the
mask blocks anyway; under AP-FT (VLM frozen) the prefix pass builds no autograd graph.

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
from morphformer.model.masks import attention_masks, prefix_mask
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


def attention(q: Tensor, k: Tensor, v: Tensor, mask: Tensor, kt_rows: int) -> Tensor:
    """q [b, h, Q, hd], k/v [b, kv_h, K, hd], mask [b, h|1, Q, K] additive -> [b, Q, h * hd].

    kt_rows: the last kt_rows query rows are kinematic tokens, the only rows whose mask can hold a
    learned KT->KT bias (`masks.attention_masks`). The one attention call of every layer and stream:
    tests read the attention probabilities by wrapping it.
    """
    if not mask.requires_grad:
        return sdpa(q, k, v, mask)
    # A mask that requires grad sends SDPA to its unfused math path for all of [Q, K]. The rows
    # before the kinematic tokens hold constants only: detached, they take the fused kernel, and
    # only the KT rows keep the bias's gradient. Either part may be empty (the last layer reads no
    # KT row), and SDPA is not called on zero rows.
    split = q.shape[2] - kt_rows
    parts = [(q[:, :, :split], mask[:, :, :split].detach()), (q[:, :, split:], mask[:, :, split:])]
    return torch.cat([sdpa(rows, k, v, rows_mask) for rows, rows_mask in parts if rows.shape[2]], dim=1)


def gated_readout(q: Tensor, k: Tensor, v: Tensor, key_mask: Tensor, gate: Tensor) -> Tensor:
    """The action rows' zero-init gated attention over the kinematic tokens alone (`kt_gate`):
    q [b, h, Q, hd], k/v [b, kv_h, N, hd] (the KT keys), key_mask [b, 1, 1, N], gate [h] -> [b, Q, h * hd]."""
    out = F.scaled_dot_product_attention(q, k, v, attn_mask=key_mask.to(q.dtype), enable_gqa=True)
    return (gate.to(q.dtype)[None, :, None, None] * out).transpose(1, 2).flatten(2)


def transformer_layer(
    layer: GemmaLayer,
    x: Tensor,
    cond: Tensor | None,
    mask: Tensor,
    rope: tuple[Tensor, Tensor],
    num_kt: int,
    past_kv: tuple[Tensor, Tensor] | None = None,
    rows: slice | None = None,
    readout: tuple[Tensor, Tensor] | None = None,
) -> tuple[Tensor, tuple[Tensor, Tensor]]:
    """One layer of one stream: x [b, t, w] -> new hidden states of `rows`, and this call's (keys, values).

    rope: cos/sin of x's positions; past_kv: keys/values of earlier tokens (the prefix's, when x is
    the suffix), prepended to x's; num_kt: the kinematic tokens are x's last num_kt rows (their mask
    rows hold the KT->KT bias, see `attention`); rows: the rows whose new hidden states are needed
    (default all). The other rows only give keys and values (their queries, o_proj and MLP are
    skipped): at the last layer, the prefix and the kinematic tokens. readout: (this layer's gate
    [heads], the KT key mask) of `kt_gate`: the action rows add `gated_readout` over the KT keys
    (their own mask blocks the KT columns).
    """
    q, k, v, gate = layer.qkv(x, cond)
    q, k = apply_rope(q, *rope), apply_rope(k, *rope)
    new_kv = (k, v)
    if past_kv is not None:
        k, v = torch.cat([past_kv[0], k], dim=2), torch.cat([past_kv[1], v], dim=2)
    kt_rows = num_kt
    if rows is not None:
        kt_rows = max(0, rows.stop - max(rows.start, x.shape[1] - num_kt))  # the KT rows kept
        q, mask, x = q[:, :, rows], mask[:, :, rows], x[:, rows]
    attn = attention(q, k, v, mask, kt_rows)
    if readout is not None:
        num_actions = q.shape[2] - kt_rows  # the action rows come first
        kt_keys = slice(k.shape[2] - num_kt, None)
        gated = gated_readout(q[:, :, :num_actions], k[:, :, kt_keys], v[:, :, kt_keys], readout[1], readout[0])
        attn = torch.cat([attn[:, :num_actions] + gated, attn[:, num_actions:]], dim=1)
    return layer.finish(x, attn, gate, cond), new_kv


class ContinuousToken(nn.Module):
    """A vector [b, d_in] -> one prefix token [b, 1, w]: Linear -> SiLU -> Linear."""

    def __init__(self, in_dim: int, width: int):
        super().__init__()
        self.fc_in, self.fc_out = nn.Linear(in_dim, width), nn.Linear(width, width)

    def forward(self, x: Tensor) -> Tensor:
        return self.fc_out(F.silu(self.fc_in(x)))[:, None]


class LocalizationHead(nn.Module):
    """Image tokens [b, N, w] (valid [b, N]) -> the environment state [b, E]. Learned queries each
    attend over the valid tokens of all cameras (so any camera count works); their pooled tokens
    -> Linear. An image-free row pools uniformly over the padding."""

    def __init__(self, width: int, out_dim: int, num_queries: int = 4):
        super().__init__()
        self.queries = nn.Parameter(torch.randn(num_queries, width) * width**-0.5)
        self.out = nn.Linear(num_queries * width, out_dim)

    def forward(self, tokens: Tensor, valid: Tensor) -> Tensor:
        scores = torch.einsum("qw,bnw->bqn", self.queries.to(tokens.dtype), tokens) * tokens.shape[-1] ** -0.5
        scores = scores.masked_fill(~valid[:, None], torch.finfo(scores.dtype).min)
        return self.out((scores.softmax(-1) @ tokens).flatten(1))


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
        self.state_proj = ContinuousToken(config.max_state_dim, config.vlm.width) if config.state_token else None
        self.env_state_proj = ContinuousToken(config.env_state_dim, config.vlm.width) if config.env_state_dim else None
        self.localization = (
            LocalizationHead(config.vlm.width, config.localization_dim) if config.localization_dim else None
        )
        self.localization_proj = (
            ContinuousToken(config.localization_dim, config.vlm.width) if config.localization_token else None
        )
        self.morphology = None
        if config.morphology.enabled:
            e = config.expert
            self.morphology = Morphology(config.morphology, config.horizon, e.width, e.depth, e.num_heads)

    @property
    def dtype(self) -> torch.dtype:
        return self.action_in_proj.weight.dtype

    # ---- embeddings -------------------------------------------------------------------------

    def embed_prefix(self, obs: Observation) -> tuple[Tensor, Tensor]:
        """-> prefix [b, P, w_vlm] (image tokens of each camera, the localisation token and the
        continuous state tokens if configured, then the prompt tokens), valid [b, P] bool. No cameras:
        no vision tower call and no localisation token."""
        cameras = list(obs.images)
        tokens, valid = [], []
        if cameras:
            images = torch.cat([obs.images[c] for c in cameras], dim=0)  # all cameras in one tower call
            tokens += self.projector(self.vision(images)).chunk(len(cameras), dim=0)
            valid += [obs.image_masks[c][:, None].expand(-1, tokens[0].shape[1]) for c in cameras]
            if self.localization_proj is not None:
                # Gradient stopped: the head learns from its own MSE only, and the policy reads its
                # prediction as evaluation will give it.
                predicted, has_camera = self.localize(obs, torch.cat(tokens, dim=1), torch.cat(valid, dim=1))
                tokens.append(self.localization_proj(predicted.detach().to(self.dtype)))
                valid.append(has_camera[:, None])
        for proj, value, name in (
            (self.state_proj, obs.state, "state"),
            (self.env_state_proj, obs.env_state, "env_state"),
        ):
            if proj is not None:
                if value is None:
                    raise ValueError(
                        f"this model reads the observation's {name} (a continuous token); the batch has none"
                    )
                tokens.append(proj(value.to(self.dtype)))
                valid.append(torch.ones_like(obs.token_mask[:, :1]))
        dtype = tokens[0].dtype if tokens else self.dtype
        tokens.append(self.vlm.embed(obs.tokens).to(dtype))
        return torch.cat(tokens, dim=1), torch.cat(valid + [obs.token_mask], dim=1).bool()

    def time_condition(self, time: Tensor) -> Tensor:
        """time [b] -> adaRMS condition [b, w_expert] = swish(mlp_out(swish(mlp_in(sincos(t)))))."""
        c = self.config
        emb = posemb_sincos(time, c.expert.width, c.time_min_period, c.time_max_period).to(time.dtype)
        return F.silu(self.time_mlp_out(F.silu(self.time_mlp_in(emb.to(self.dtype)))))

    def embed_suffix(self, x_t: Tensor, emb: EmbodimentBatch | None) -> Tensor:
        """x_t [b, H, 32] -> suffix [b, H + N, w_expert]: the action tokens, then the kinematic tokens."""
        actions = self.action_in_proj(x_t.to(self.dtype))
        if self.morphology is None:
            return actions
        return torch.cat([actions, self.morphology.tokens(x_t.to(self.dtype), emb)], dim=1)

    def suffix_masks(self, prefix_valid: Tensor, emb: EmbodimentBatch | None) -> list[Tensor]:
        """Per-layer additive masks [b, heads|1, H + N, P + H + N] of the suffix rows over [prefix | suffix].

        Built once per forward or `sample_actions` call: they depend on the embodiments, not on x_t."""
        c = self.config
        if self.morphology is None:
            kt_valid, biases = None, [None] * c.expert.depth
        elif emb is None:
            raise ValueError("the morphology model needs the EmbodimentBatch of the batch")
        else:
            kt_valid, biases = self.morphology.token_valid(emb), self.morphology.layer_biases(emb, self.dtype)
        return attention_masks(
            prefix_valid,
            num_actions=c.horizon,
            kt_valid=kt_valid,
            kt_biases=biases,
            kt_attend_actions=c.morphology.kt_attend_actions,
            actions_attend_kt=not c.morphology.kt_gate,
            queries="suffix",
            dtype=self.dtype,
        )

    # ---- transformer ------------------------------------------------------------------------

    def run_layers(
        self,
        stack: GemmaStack,
        x: Tensor,
        cond: Tensor | None,
        masks: list[Tensor],
        positions: Tensor,
        num_kt: int,
        cache: KVCache | None = None,
        *,
        rows: slice | None = None,
        readout: tuple[Tensor, Tensor] | None = None,
    ) -> tuple[Tensor, KVCache]:
        """The layer loop of one stream -> (final-normed output of `rows`, per-layer K/V of x).

        num_kt: the kinematic tokens, x's last num_kt rows (0 without them); cache: per-layer K/V of
        the tokens before x (the prefix); rows: the rows read from the result (default all), the
        only ones the last layer computes (see `transformer_layer`); readout: `Morphology.readout`
        (gates [L, heads], KT key mask), whose layer-l gate goes to layer l."""
        rope = rope_cos_sin(positions, self.config.vlm.head_dim, x.dtype)
        use_checkpoint = self.config.gradient_checkpointing and self.training and torch.is_grad_enabled()
        new_cache = []
        for i, mask in enumerate(masks):
            past = None if cache is None else cache[i]
            keep = rows if i == len(masks) - 1 else None
            layer_readout = None if readout is None else (readout[0][i], readout[1])
            args = (stack.layers[i], x, cond, mask, rope, num_kt, past, keep, layer_readout)
            if use_checkpoint:
                x, kv = checkpoint(transformer_layer, *args, use_reentrant=False)
            else:
                x, kv = transformer_layer(*args)
            new_cache.append(kv)
        return stack.norm(x, cond)[0], new_cache

    def prefix_cache(self, obs: Observation) -> tuple[KVCache, Tensor]:
        """The VLM over the prefix -> (per-layer K/V [b, kv_heads, P, hd], prefix_valid [b, P]).

        The prefix attends to itself only, so this one pass serves training and sampling alike;
        with the VLM frozen (AP-FT) it builds no autograd graph."""
        prefix, prefix_valid = self.embed_prefix(obs)
        return self.prefix_kv(prefix, prefix_valid), prefix_valid

    def prefix_kv(self, prefix: Tensor, prefix_valid: Tensor) -> KVCache:
        """The VLM's layers over the embedded prefix [b, P, w_vlm] -> per-layer K/V."""
        masks = [prefix_mask(prefix_valid, prefix.dtype)] * self.config.vlm.depth
        positions = prefix_valid.cumsum(-1) - 1
        _, cache = self.run_layers(self.vlm, prefix, None, masks, positions, 0, rows=slice(0, 0))  # only K/V are read
        return cache

    def velocity(
        self,
        cache: KVCache,
        prefix_valid: Tensor,
        masks: list[Tensor],
        x_t: Tensor,
        time: Tensor,
        emb: EmbodimentBatch | None,
    ) -> Tensor:
        """The expert over the suffix of x_t [b, H, 32], attending to the prefix's K/V -> v_t [b, H, 32] float32.

        masks: `suffix_masks`."""
        suffix = self.embed_suffix(x_t, emb)
        horizon = self.config.horizon
        positions = prefix_valid.sum(-1, keepdim=True) + torch.arange(suffix.shape[1], device=x_t.device)
        num_kt = suffix.shape[1] - horizon  # the kinematic tokens after the actions
        cond = self.time_condition(time)
        readout = None if self.morphology is None else self.morphology.readout(emb, suffix.dtype)
        out, _ = self.run_layers(
            self.expert, suffix, cond, masks, positions, num_kt, cache, rows=slice(0, horizon), readout=readout
        )
        return self.action_out_proj(out[:, :horizon]).float()

    def forward_velocity(
        self, obs: Observation, x_t: Tensor, time: Tensor, emb: EmbodimentBatch | None = None
    ) -> Tensor:
        """One forward, the prefix pass then the suffix over its K/V -> v_t [b, H, 32] float32
        (`compute_loss` runs the same two passes, keeping the embedded prefix for localisation)."""
        cache, prefix_valid = self.prefix_cache(obs)
        return self.velocity(cache, prefix_valid, self.suffix_masks(prefix_valid, emb), x_t, time, emb)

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
        """The training loss [b] (`compute_losses`'s "loss")."""
        return self.compute_losses(obs, actions, action_dim_mask, emb, noise, time)["loss"]

    def compute_losses(
        self,
        obs: Observation,
        actions: Tensor,
        action_dim_mask: Tensor,
        emb: EmbodimentBatch | None = None,
        noise: Tensor | None = None,
        time: Tensor | None = None,
    ) -> dict[str, Tensor]:
        """actions [b, H, 32] (zero-padded), action_dim_mask [b, 32] bool -> per-sample losses [b]:
        "loss", what training minimises, and with `localization_dim` its two parts, "flow" and
        "localization" (`localization_loss`; loss = flow + localization_weight * localization).

        x_t = t * noise + (1 - t) * actions, target u = noise - actions; the flow MSE averages over all
        32 dims (openpi; padded targets are 0) or over the real action dims of each sample
        (`loss_over_real_dims`, LeRobot).
        """
        actions = actions.float()
        noise = torch.randn_like(actions) if noise is None else noise
        time = sample_time(actions.shape[0], actions.device) if time is None else time
        t = time[:, None, None]
        x_t = t * noise + (1 - t) * actions
        prefix, prefix_valid = self.embed_prefix(obs)
        cache = self.prefix_kv(prefix, prefix_valid)
        v_t = self.velocity(cache, prefix_valid, self.suffix_masks(prefix_valid, emb), x_t, time, emb)
        error = (v_t - (noise - actions)).square()  # [b, H, 32]
        if self.config.loss_over_real_dims:
            dims = action_dim_mask.to(error.dtype)[:, None, :]
            flow = (error * dims).sum(dim=(1, 2)) / (dims.sum(dim=(1, 2)) * error.shape[1])
        else:
            flow = error.mean(dim=(1, 2))
        if self.localization is None:
            return {"loss": flow}
        localization = self.localization_loss(obs, prefix, prefix_valid)
        return {
            "loss": flow + self.config.localization_weight * localization,
            "flow": flow,
            "localization": localization,
        }

    def localization_loss(self, obs: Observation, prefix: Tensor, prefix_valid: Tensor) -> Tensor:
        """The localisation head over the prefix's image tokens (its first rows) -> MSE [b] against
        the normalised environment state `obs.env_state` [b, E] (weighted by `localization_dim_weights`);
        0 for a row without a camera."""
        num_image_tokens = len(obs.images) * self.config.image_tokens
        if not num_image_tokens or obs.env_state is None:
            raise ValueError(
                "localization_dim trains on the image tokens against the environment state: the batch needs "
                "cameras and an environment state (bind the datasets with env_state_key=observation.environment_state)"
            )
        predicted, has_camera = self.localize(obs, prefix, prefix_valid)
        error = (predicted - obs.env_state.float()).square()  # [b, E]
        if self.config.localization_dim_weights:
            weights = error.new_tensor(self.config.localization_dim_weights)
            mse = (error * weights).sum(-1) / weights.sum()
        else:
            mse = error.mean(-1)
        return mse * has_camera

    def localize(self, obs: Observation, prefix: Tensor, prefix_valid: Tensor) -> tuple[Tensor, Tensor]:
        """The localisation head over the prefix's image tokens -> the normalised environment state it
        predicts [b, E] float32, and whether each row has a camera [b] bool."""
        num_image_tokens = len(obs.images) * self.config.image_tokens
        valid = prefix_valid[:, :num_image_tokens]
        return self.localization(prefix[:, :num_image_tokens], valid).float(), valid.any(-1)

    @torch.no_grad()
    def sample_actions(
        self,
        obs: Observation,
        emb: EmbodimentBatch | None = None,
        noise: Tensor | None = None,
        num_steps: int | None = None,
    ) -> Tensor:
        """Euler integration of the velocity from t = 1 (noise) to t = 0 -> actions [b, H, 32] float32."""
        num_steps = num_steps or self.config.num_steps
        b, device = obs.batch_size, obs.tokens.device
        shape = (b, self.config.horizon, self.config.max_action_dim)
        x_t = torch.randn(shape, device=device) if noise is None else noise.float()
        cache, prefix_valid = self.prefix_cache(obs)
        masks = self.suffix_masks(prefix_valid, emb)
        dt = -1.0 / num_steps
        for step in range(num_steps):
            time = torch.full((b,), 1.0 + step * dt, dtype=torch.float32, device=device)
            x_t = x_t + dt * self.velocity(cache, prefix_valid, masks, x_t, time, emb)
        return x_t
