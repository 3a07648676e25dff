"""The pi0.5 model on the `tiny` preset: shapes, flow-matching loss, the prefix/suffix passes, KV cache, attention rows."""

import dataclasses

import pytest
import torch
import torch.nn.functional as F
from model_helpers import every_row

from morphformer.embodiment import load_embodiment
from morphformer.embodiment.core import EmbodimentBatch
from morphformer.errors import ConfigError
from morphformer.model import (
    MorphologyConfig,
    Observation,
    Pi05Policy,
    get_config,
    pi05,
)
from morphformer.model.gemma import apply_rope, rope_cos_sin
from morphformer.model.masks import attention_masks

B = 2


def make_policy(**overrides) -> Pi05Policy:
    """A tiny policy whose zero-initialised adaRMS layers are randomised, so that every gate is open
    (at init the expert's residual branches are gated shut and the prefix would not matter)."""
    torch.manual_seed(0)
    policy = Pi05Policy(get_config("tiny", **overrides))
    with torch.no_grad():
        for name, param in policy.named_parameters():
            if ".dense." in name or name.endswith("norm.weight"):  # the layernorms too
                param.normal_(0.0, 0.1)
    return policy.eval()


def make_obs(policy: Pi05Policy, seed: int = 1) -> Observation:
    g = torch.Generator().manual_seed(seed)
    c = policy.config
    s = c.vision.image_size
    token_mask = torch.ones(B, 10, dtype=torch.bool)
    token_mask[1, 6:] = False
    return Observation(
        images={cam: torch.rand(B, 3, s, s, generator=g) * 2 - 1 for cam in ("scene", "wrist")},
        image_masks={"scene": torch.ones(B, dtype=torch.bool), "wrist": torch.tensor([True, False])},
        tokens=torch.randint(0, c.vocab_size, (B, 10), generator=g),
        token_mask=token_mask,
    )


def actions_and_dims(policy: Pi05Policy):
    g = torch.Generator().manual_seed(2)
    actions = torch.zeros(B, policy.config.horizon, 32)
    actions[..., :7] = torch.randn(B, policy.config.horizon, 7, generator=g)
    dims = torch.zeros(B, 32, dtype=torch.bool)
    dims[:, :7] = True
    return actions, dims


def test_loss_is_per_sample_finite_and_backpropagates_to_every_parameter():
    policy = make_policy().train()
    actions, dims = actions_and_dims(policy)
    loss = policy.compute_loss(make_obs(policy), actions, dims)
    assert loss.shape == (B,) and torch.isfinite(loss).all()
    loss.mean().backward()
    no_grad = [n for n, p in policy.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    # only the suffix output is read: of the VLM's last layer only K/V matter, its norm is unused
    last = f"vlm.layers.{policy.config.vlm.depth - 1}."
    unused = [
        "self_attn.q_proj",
        "self_attn.o_proj",
        "post_attention_layernorm",
        "mlp.gate_proj",
        "mlp.up_proj",
        "mlp.down_proj",
    ]
    assert sorted(no_grad) == sorted([last + u + ".weight" for u in unused] + ["vlm.norm.weight"])


def test_loss_averages_over_all_32_dims_by_default_and_over_real_dims_for_lerobot_parity():
    policy = make_policy()
    obs = make_obs(policy)
    actions, dims = actions_and_dims(policy)
    noise, time = torch.randn(B, policy.config.horizon, 32), torch.tensor([0.3, 0.8])
    with torch.no_grad():
        all_dims = policy.compute_loss(obs, actions, dims, noise=noise, time=time)
        v = policy.forward_velocity(obs, time[:, None, None] * noise + (1 - time[:, None, None]) * actions, time)
    torch.testing.assert_close(all_dims, (v - (noise - actions)).square().mean(dim=(1, 2)))

    lerobot = make_policy(loss_over_real_dims=True)
    with torch.no_grad():
        masked = lerobot.compute_loss(obs, actions, dims, noise=noise, time=time)
    torch.testing.assert_close(masked, (v - (noise - actions))[..., :7].square().mean(dim=(1, 2)))


def _fit_and_sample(**overrides) -> tuple[torch.Tensor, torch.Tensor]:
    """A tiny policy fitted for 150 steps to one observation's actions -> (sampled [B, H, 32], targets)."""
    torch.manual_seed(0)
    policy = Pi05Policy(get_config("tiny", **overrides))
    obs = make_obs(policy)
    actions, dims = actions_and_dims(policy)
    optimizer = torch.optim.AdamW(policy.parameters(), lr=3e-3)
    for _ in range(150):
        optimizer.zero_grad()
        policy.compute_loss(obs, actions, dims).mean().backward()
        optimizer.step()
    policy.eval()
    torch.manual_seed(1)
    return policy.sample_actions(obs), actions


def test_sampling_ends_with_the_padded_dims_where_training_put_them():
    """Trained over all 32 dims, the padded dims' velocity is learned: sampling brings them to 0
    (their training target). Trained over the real dims only (LeRobot), they stay near their noise."""
    sampled, _ = _fit_and_sample()
    padded = sampled[..., 7:].abs().mean()
    assert padded < 0.25
    unsupervised, _ = _fit_and_sample(loss_over_real_dims=True)
    assert unsupervised[..., 7:].abs().mean() > 3 * padded


def panda_policy_and_inputs(variant: str):
    """A tiny `variant` policy (eval mode) with its adaRMS gates open and its morphology modules
    randomised (so every path carries signal), a Panda EmbodimentBatch, and (obs, x_t, time)."""
    torch.manual_seed(0)
    policy = Pi05Policy(get_config("tiny", variant)).eval()
    with torch.no_grad():
        for name, param in policy.named_parameters():
            if ".dense." in name or "morphology" in name:
                param.normal_(0.0, 0.1)
    emb = EmbodimentBatch.from_embodiments([load_embodiment("panda")]).repeat(B)
    return policy, emb, (make_obs(policy), torch.randn(B, policy.config.horizon, 32), torch.tensor([0.2, 0.7]))


def joint_velocity(
    policy: Pi05Policy, obs: Observation, x_t: torch.Tensor, time: torch.Tensor, emb=None
) -> torch.Tensor:
    """Reference: one attention per layer over the whole sequence [prefix | suffix] with its
    `queries="all"` mask, every row of every layer computed (openpi's and LeRobot's training forward)."""
    c = policy.config
    prefix, valid = policy.embed_prefix(obs)
    suffix = policy.embed_suffix(x_t, emb)
    m = policy.morphology
    kt = {"kt_valid": None, "kt_biases": [None] * c.expert.depth}
    if m is not None:
        kt = {"kt_valid": m.token_valid(emb), "kt_biases": m.layer_biases(emb, torch.float32)}
    kt["kt_attend_actions"] = c.morphology.kt_attend_actions
    masks = attention_masks(valid, num_actions=c.horizon, queries="all", dtype=torch.float32, **kt)
    positions = torch.cat([valid.cumsum(-1) - 1, valid.sum(-1, keepdim=True) + torch.arange(suffix.shape[1])], 1)
    rope = rope_cos_sin(positions, c.vlm.head_dim, torch.float32)
    xs, conds = [prefix, suffix], [None, policy.time_condition(time)]
    for layers, mask in zip(zip(policy.vlm.layers, policy.expert.layers, strict=True), masks, strict=True):
        qkv = [layer.qkv(x, cond) for layer, x, cond in zip(layers, xs, conds, strict=True)]
        q, k, v = (torch.cat([t[i] for t in qkv], dim=2) for i in range(3))
        out = F.scaled_dot_product_attention(
            apply_rope(q, *rope), apply_rope(k, *rope), v, attn_mask=mask, enable_gqa=True
        )
        outs = out.transpose(1, 2).flatten(2).split([x.shape[1] for x in xs], dim=1)
        xs = [layer.finish(x, o, t[3], cond) for layer, x, o, t, cond in zip(layers, xs, outs, qkv, conds, strict=True)]
    return policy.action_out_proj(policy.expert.norm(xs[1], conds[1])[0][:, : c.horizon]).float()


@pytest.mark.parametrize("variant", ["baseline", "kt_mix_film_akt", "kt_soft"])
def test_prefix_pass_then_suffix_equals_one_joint_attention_over_both(variant):
    """The prefix never attends to the suffix, so the model runs it as its own pass and the suffix
    reads its K/V. Velocity and every gradient (Full-FT: through the prefix K/V into the VLM) equal
    the joint computation's."""
    policy, emb, (obs, x_t, time) = panda_policy_and_inputs(variant)
    policy.train()
    results = []
    for forward in (policy.forward_velocity, lambda *args: joint_velocity(policy, *args)):
        policy.zero_grad(set_to_none=True)
        v_t = forward(obs, x_t, time, emb)
        v_t.square().sum().backward()
        grads = {n: torch.zeros_like(p) if p.grad is None else p.grad for n, p in policy.named_parameters()}
        results.append((v_t.detach(), grads))
    (v_split, grads_split), (v_joint, grads_joint) = results
    torch.testing.assert_close(v_split, v_joint, rtol=1e-5, atol=1e-6)
    assert grads_joint["vlm.layers.0.mlp.up_proj.weight"].abs().sum() > 0  # the VLM trains through the prefix K/V
    for name, grad in grads_joint.items():
        torch.testing.assert_close(
            grads_split[name], grad, rtol=1e-4, atol=1e-5, msg=lambda m, name=name: f"{name}: {m}"
        )


def test_a_frozen_prefix_keeps_no_activations_for_backward():
    """AP-FT (VLM frozen): the prefix pass builds no graph, so autograd saves no tensor of the
    prefix's own length (its hidden states, MLP activations, Q/K/V), only the suffix's and the
    [prefix | suffix] keys and values the suffix reads. A joint pass over both streams saves the
    VLM's activations too: the prefix rows are computed together with the suffix's."""
    policy = make_policy().train()
    for name, param in policy.named_parameters():
        param.requires_grad_(not name.startswith(("vision.", "projector.", "vlm.")))
    obs, x_t, time = make_obs(policy), torch.randn(B, policy.config.horizon, 32), torch.tensor([0.2, 0.7])
    prefix_len = policy.embed_prefix(obs)[0].shape[1]
    prefix_shaped = []
    for forward in (policy.forward_velocity, lambda *args: joint_velocity(policy, *args)):
        shapes: list[torch.Size] = []

        def pack(t: torch.Tensor, shapes: list[torch.Size] = shapes) -> torch.Tensor:
            shapes.append(t.shape)
            return t

        with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
            forward(obs, x_t, time).square().sum().backward()
        prefix_shaped.append([shape for shape in shapes if prefix_len in shape[1:3]])
    split, joint = prefix_shaped
    assert split == [] and joint


def test_padded_tokens_and_missing_cameras_change_nothing():
    policy = make_policy()
    obs = make_obs(policy)
    tokens = obs.tokens.clone()
    tokens[1, 6:] = 3  # padded prompt tokens of sample 1
    images = dict(obs.images, wrist=obs.images["wrist"].clone())
    images["wrist"][1] = 0.5  # the missing camera of sample 1
    changed = Observation(images, obs.image_masks, tokens, obs.token_mask)
    noise = torch.randn(B, policy.config.horizon, 32)
    torch.testing.assert_close(policy.sample_actions(obs, noise=noise), policy.sample_actions(changed, noise=noise))


def test_sample_actions_is_deterministic_given_noise():
    policy = make_policy()
    obs = make_obs(policy)
    noise = torch.randn(B, policy.config.horizon, 32)
    first = policy.sample_actions(obs, noise=noise)
    assert first.shape == (B, policy.config.horizon, 32) and first.dtype == torch.float32
    torch.testing.assert_close(first, policy.sample_actions(obs, noise=noise), rtol=0, atol=0)
    assert not torch.allclose(first, policy.sample_actions(obs, noise=noise + 1))


@pytest.mark.parametrize("num_steps", [1, 10])
def test_kv_cache_sampling_equals_recomputing_the_whole_sequence(num_steps):
    policy = make_policy()
    obs = make_obs(policy)
    noise = torch.randn(B, policy.config.horizon, 32)
    cached = policy.sample_actions(obs, noise=noise, num_steps=num_steps)
    x_t, dt = noise, -1.0 / num_steps
    with torch.no_grad():
        for step in range(num_steps):
            x_t = x_t + dt * policy.forward_velocity(obs, x_t, torch.full((B,), 1.0 + step * dt))
    torch.testing.assert_close(cached, x_t, rtol=1e-5, atol=1e-5)


def test_gradient_checkpointing_gives_the_same_gradients():
    grads = []
    for flag in (False, True):
        policy = make_policy(gradient_checkpointing=flag).train()
        actions, dims = actions_and_dims(policy)
        noise, time = torch.randn(B, policy.config.horizon, 32), torch.tensor([0.3, 0.8])
        policy.compute_loss(make_obs(policy), actions, dims, noise=noise, time=time).sum().backward()
        grads.append(policy.expert.layers[0].self_attn.q_proj.weight.grad)
    torch.testing.assert_close(grads[0], grads[1])


def test_a_bfloat16_model_computes_what_the_float32_model_does_to_bfloat16_precision():
    full, half = make_policy(), make_policy().to(torch.bfloat16)
    obs = make_obs(full)
    actions, dims = actions_and_dims(full)
    noise, time = torch.randn(B, full.config.horizon, 32), torch.tensor([0.3, 0.8])
    with torch.no_grad():
        loss = [policy.compute_loss(obs, actions, dims, noise=noise, time=time) for policy in (full, half)]
        sampled = [policy.sample_actions(obs, noise=noise) for policy in (full, half)]
    assert loss[1].dtype == sampled[1].dtype == torch.float32  # float32 out, whatever the weights
    torch.testing.assert_close(loss[1], loss[0], rtol=5e-3, atol=0)  # measured: 5e-4
    torch.testing.assert_close(sampled[1], sampled[0], rtol=0, atol=0.03)  # measured: 0.007, actions ~0.9


def test_vanilla_model_has_no_morphology_parameters():
    policy = make_policy()
    assert policy.morphology is None
    assert not [
        n
        for n, _ in policy.named_parameters()
        if not n.startswith(
            (
                "vision.",
                "projector.",
                "vlm.",
                "expert.",
                "action_in_proj.",
                "action_out_proj.",
                "time_mlp_in.",
                "time_mlp_out.",
            )
        )
    ]
    with_kt = Pi05Policy(get_config("tiny", "kt_mix_film"))
    assert {n.split(".")[0] for n, _ in with_kt.named_parameters()} - {
        n.split(".")[0] for n, _ in policy.named_parameters()
    } == {"morphology"}


@pytest.mark.parametrize("variant", ["baseline", "kt_mix_film_akt"])
def test_skipping_the_unread_rows_of_the_last_layer_changes_nothing(variant):
    policy, emb, (obs, x_t, time) = panda_policy_and_inputs(variant)
    with torch.no_grad():
        with every_row():
            all_rows = policy.forward_velocity(obs, x_t, time, emb)
        read_rows = policy.forward_velocity(obs, x_t, time, emb)
    torch.testing.assert_close(read_rows, all_rows, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize(("topology", "per_head"), [("soft", False), ("adj_v1_0", True)])
def test_splitting_the_query_rows_of_a_learned_bias_changes_nothing(topology, per_head, monkeypatch):
    """A learned KT->KT bias makes the mask require grad, and `attention` then runs the rows before
    the KT rows (constant mask) and the KT rows (bias) as two SDPA calls. The reference counts every
    row as a KT row: one call over the whole grad-carrying mask, the computation before the split."""
    torch.manual_seed(0)
    morphology = MorphologyConfig(kinematic_tokens=True, topology=topology, soft_per_head=per_head)
    policy = Pi05Policy(get_config("tiny").replace(morphology=morphology)).train()
    with torch.no_grad():
        for name, param in policy.named_parameters():
            if ".dense." in name:
                param.normal_(0.0, 0.1)
            elif name.startswith("morphology."):  # the topology too: non-zero, per-pair biases
                param.normal_(0.0, 0.5)
    emb = EmbodimentBatch.from_embodiments([load_embodiment("panda")]).repeat(B)
    obs, (actions, dims) = make_obs(policy), actions_and_dims(policy)
    noise, time = torch.randn(B, policy.config.horizon, 32), torch.tensor([0.3, 0.8])
    sdpa, attention = pi05.sdpa, pi05.attention
    grad_rows: list[int] = []  # the query rows of each SDPA call whose mask requires grad

    def spy(q, k, v, mask):
        if mask.requires_grad:
            grad_rows.append(q.shape[2])
        return sdpa(q, k, v, mask)

    def loss_and_grads() -> tuple[torch.Tensor, dict[str, torch.Tensor], list[int]]:
        policy.zero_grad(set_to_none=True)
        grad_rows.clear()
        loss = policy.compute_loss(obs, actions, dims, emb, noise=noise, time=time)
        loss.sum().backward()
        return loss.detach(), {n: p.grad for n, p in policy.named_parameters() if p.grad is not None}, list(grad_rows)

    monkeypatch.setattr(pi05, "sdpa", spy)
    loss, grads, split_rows = loss_and_grads()
    monkeypatch.setattr(pi05, "attention", lambda q, k, v, mask, kt_rows: attention(q, k, v, mask, q.shape[2]))
    ref_loss, ref_grads, single_rows = loss_and_grads()

    num_kt, depth = emb.max_joints, policy.config.expert.depth
    assert split_rows == [num_kt] * (depth - 1)  # the last layer reads no KT row: no grad-carrying call
    assert len(single_rows) == depth and min(single_rows) > num_kt
    torch.testing.assert_close(loss, ref_loss, rtol=1e-6, atol=1e-6)
    assert grads.keys() == ref_grads.keys()
    for name, grad in grads.items():
        torch.testing.assert_close(grad, ref_grads[name], rtol=1e-5, atol=1e-5, msg=lambda m, name=name: f"{name}: {m}")
    # the bias's own gradients are ~1e-6 here (they reach the loss through KT keys/values only):
    # compare them at their own scale too
    topology = [name for name in grads if name.startswith("morphology.topology")]
    for name in topology:
        scale = ref_grads[name].abs().max().item()
        assert scale > 0
        torch.testing.assert_close(grads[name], ref_grads[name], rtol=1e-5, atol=1e-5 * scale)
    assert topology


def test_a_state_track_model_calls_no_vision_tower_and_reads_its_continuous_state_tokens(monkeypatch):
    policy = make_policy(state_token=True, env_state_dim=14)
    monkeypatch.setattr(policy.vision, "forward", lambda images: pytest.fail("the vision tower ran without cameras"))
    g = torch.Generator().manual_seed(3)
    base = make_obs(policy)
    obs = Observation(
        {},
        {},
        base.tokens,
        base.token_mask,
        state=torch.randn(B, 32, generator=g),
        env_state=torch.randn(B, 14, generator=g),
    )
    x_t, time = torch.randn(B, policy.config.horizon, 32, generator=g), torch.tensor([0.4, 0.9])
    with torch.no_grad():
        v = policy.forward_velocity(obs, x_t, time)
        moved_object = dataclasses.replace(obs, env_state=obs.env_state + 0.5)
        moved_robot = dataclasses.replace(obs, state=obs.state + 0.5)
        assert not torch.allclose(policy.forward_velocity(moved_object, x_t, time), v)
        assert not torch.allclose(policy.forward_velocity(moved_robot, x_t, time), v)
    with pytest.raises(ValueError, match="env_state"):
        policy.forward_velocity(dataclasses.replace(obs, env_state=None), x_t, time)


def test_the_environment_state_is_read_one_way_only():
    get_config("tiny", env_state_in_prompt=True)  # the prompt alone is fine
    with pytest.raises(ConfigError, match="one way"):
        get_config("tiny", env_state_dim=14, env_state_in_prompt=True)


def test_localization_adds_the_image_tokens_env_state_error_to_the_loss_and_sampling_never_reads_it():
    policy = make_policy(localization_dim=14, localization_weight=0.5)
    actions, dims = actions_and_dims(policy)
    g = torch.Generator().manual_seed(4)
    obs = dataclasses.replace(make_obs(policy), env_state=torch.randn(B, 14, generator=g))
    noise, time = torch.randn(B, policy.config.horizon, 32, generator=g), torch.tensor([0.3, 0.8])
    with torch.no_grad():
        losses = policy.compute_losses(obs, actions, dims, noise=noise, time=time)
        torch.testing.assert_close(losses["loss"], losses["flow"] + 0.5 * losses["localization"])
        x_t = time[:, None, None] * noise + (1 - time[:, None, None]) * actions
        expected_flow = (policy.forward_velocity(obs, x_t, time) - (noise - actions)).square().mean(dim=(1, 2))
        torch.testing.assert_close(losses["flow"], expected_flow)
        loss = losses["loss"]
        moved = dataclasses.replace(obs, env_state=obs.env_state + 1.0)
        assert (policy.compute_loss(moved, actions, dims, noise=noise, time=time) != loss).all()
        torch.manual_seed(5)
        sampled = policy.sample_actions(obs)
        torch.manual_seed(5)
        torch.testing.assert_close(policy.sample_actions(dataclasses.replace(obs, env_state=None)), sampled)
    with pytest.raises(ValueError, match="environment state"):
        policy.compute_loss(dataclasses.replace(obs, env_state=None), actions, dims)


XY_WEIGHTS = (1.0, 1.0) + (0.0,) * 5 + (1.0, 1.0) + (0.0,) * 5  # object xy, target xy


def test_localization_dim_weights_make_the_mse_a_weighted_mean_that_ignores_zero_weight_dims():
    policy = make_policy(localization_dim=14, localization_dim_weights=XY_WEIGHTS)
    obs = dataclasses.replace(
        make_obs(policy), env_state=torch.randn(B, 14, generator=torch.Generator().manual_seed(6))
    )
    with torch.no_grad():
        prefix, valid = policy.embed_prefix(obs)
        loss = policy.localization_loss(obs, prefix, valid)
        predicted = policy.localization(
            prefix[:, : 2 * policy.config.image_tokens], valid[:, : 2 * policy.config.image_tokens]
        )
        xy = [0, 1, 7, 8]
        torch.testing.assert_close(loss, (predicted - obs.env_state)[:, xy].square().mean(-1))
        z_and_orientation = torch.ones(14)
        z_and_orientation[xy] = 0.0
        moved = dataclasses.replace(obs, env_state=obs.env_state + 5.0 * z_and_orientation)
        torch.testing.assert_close(policy.localization_loss(moved, prefix, valid), loss)


@pytest.mark.parametrize(
    ("weights", "match"),
    [
        ((1.0, 1.0), "has 2 entries but localization_dim is 14"),
        ((0.0,) * 14, "not all 0"),
        ((-1.0,) + (1.0,) * 13, ">= 0"),
    ],
)
def test_bad_localization_dim_weights_are_refused(weights, match):
    with pytest.raises(ConfigError, match=match):
        get_config("tiny", localization_dim=14, localization_dim_weights=weights)


def test_the_localization_head_reads_only_valid_image_tokens_and_trains_the_vision_tower():
    policy = make_policy(localization_dim=14)
    obs = dataclasses.replace(make_obs(policy), env_state=torch.zeros(B, 14))
    prefix, valid = policy.embed_prefix(obs)
    n = 2 * policy.config.image_tokens
    hidden = prefix.clone()
    hidden[1, n // 2 : n] += 3.0  # sample 1's wrist camera is masked out
    head = policy.localization
    torch.testing.assert_close(head(hidden[:, :n], valid[:, :n])[1], head(prefix[:, :n], valid[:, :n])[1])
    policy.localization_loss(obs, prefix, valid).sum().backward()
    assert policy.vision.patch_embedding.weight.grad.abs().sum() > 0
    assert policy.vlm.layers[0].self_attn.q_proj.weight.grad is None  # the head sits before the VLM


def test_the_localization_token_carries_the_heads_prediction_to_the_policy_but_not_its_gradient():
    policy = make_policy(localization_dim=14, localization_token=True)
    obs = dataclasses.replace(
        make_obs(policy), env_state=torch.randn(B, 14, generator=torch.Generator().manual_seed(7))
    )
    n = 2 * policy.config.image_tokens
    prefix, valid = policy.embed_prefix(obs)
    assert prefix.shape[1] == n + 1 + obs.tokens.shape[1]
    with torch.no_grad():
        predicted, _ = policy.localize(obs, prefix, valid)
        torch.testing.assert_close(prefix[:, n], policy.localization_proj(predicted)[:, 0])
    assert valid[:, n].all()
    no_camera = dataclasses.replace(obs, image_masks={cam: torch.tensor([True, False]) for cam in obs.images})
    assert policy.embed_prefix(no_camera)[1][:, n].tolist() == [True, False]

    actions, dims = actions_and_dims(policy)
    losses = policy.compute_losses(obs, actions, dims)
    losses["flow"].sum().backward()
    assert all(p.grad is None or not p.grad.any() for p in policy.localization.parameters())
    assert policy.localization_proj.fc_in.weight.grad.abs().sum() > 0

    with torch.no_grad():
        torch.manual_seed(5)
        sampled = policy.sample_actions(dataclasses.replace(obs, env_state=None))  # evaluation has none
        policy.localization.out.bias += 1.0
        torch.manual_seed(5)
        assert not torch.allclose(policy.sample_actions(obs), sampled)


def test_the_localization_token_needs_the_localization_head():
    with pytest.raises(ConfigError, match="localization_dim > 0"):
        get_config("tiny", localization_token=True)


def test_a_model_that_localises_the_objects_may_not_also_read_them():
    for reads in ({"env_state_dim": 14}, {"env_state_in_prompt": True}):
        with pytest.raises(ConfigError, match="handed the answer"):
            get_config("tiny", localization_dim=14, **reads)
