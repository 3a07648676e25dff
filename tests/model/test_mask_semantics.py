"""Mask semantics through the model (tiny preset), read from its per-layer attention probabilities.

Full-Mask zeroes non-neighbour KT->KT attention on every layer, Mix-Mask on even
layers only; one Soft-Mask table entry moves exactly the pairs at its distance; padded joints
receive no attention; the prefix never depends on the suffix; zero-initialised morphology
modules change the actions only through the appended tokens' share of attention.
"""

import pytest
import torch
from model_helpers import forward_with_attention

from morphformer.embodiment.core import EmbodimentBatch
from morphformer.model import MorphologyConfig, Observation, Pi05Policy, get_config

B = 2
# Sample 0: two arms on a virtual root, joints 0-1-2 and 3-4 (0 and 3 two hops apart).
# Sample 1: a 3-joint chain padded to 5 joints.
TREE_SPD = [[0, 1, 2, 2, 3], [1, 0, 1, 3, 4], [2, 1, 0, 4, 5], [2, 3, 4, 0, 1], [3, 4, 5, 1, 0]]
CHAIN_SPD = [[0, 1, 2, -1, -1], [1, 0, 1, -1, -1], [2, 1, 0, -1, -1], [-1] * 5, [-1] * 5]


def embodiments() -> EmbodimentBatch:
    spd = torch.tensor([TREE_SPD, CHAIN_SPD])
    joint_mask = torch.tensor([[1, 1, 1, 1, 1], [1, 1, 1, 0, 0]], dtype=torch.bool)
    descriptors = torch.randn(B, 5, 12, generator=torch.Generator().manual_seed(3)) * joint_mask[..., None]
    return EmbodimentBatch(("tree", "chain"), joint_mask, spd == 1, spd, descriptors)


def open_gates(policy: Pi05Policy) -> Pi05Policy:
    """Randomise the zero-initialised adaRMS layers and norms: at init the expert's residual branches
    are gated shut and nothing would reach the action outputs."""
    with torch.no_grad():
        for name, param in policy.named_parameters():
            if ".dense." in name or name.endswith("norm.weight"):
                param.normal_(0.0, 0.1)
    return policy.eval()


def make_policy(randomise_morphology: bool = True, **morphology) -> Pi05Policy:
    """Tiny policy with open gates and, by default, non-trivial KT encoders / FiLM / slot embeddings."""
    torch.manual_seed(0)
    config = get_config("tiny").replace(morphology=MorphologyConfig(kinematic_tokens=True, **morphology))
    policy = open_gates(Pi05Policy(config))
    if randomise_morphology:
        with torch.no_grad():
            for name, param in policy.morphology.named_parameters():
                if not name.startswith("topology"):
                    param.normal_(0.0, 0.3)
    return policy


def make_inputs(policy: Pi05Policy, seed: int = 1) -> tuple[Observation, torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    c = policy.config
    s = c.vision.image_size
    token_mask = torch.ones(B, 8, dtype=torch.bool)
    token_mask[1, 5:] = False
    obs = Observation(
        images={"scene": torch.rand(B, 3, s, s, generator=g) * 2 - 1},
        image_masks={"scene": torch.ones(B, dtype=torch.bool)},
        tokens=torch.randint(0, c.vocab_size, (B, 8), generator=g),
        token_mask=token_mask,
    )
    x_t = torch.randn(B, c.horizon, 32, generator=g)
    x_t[1, :, 3:] = 0.0  # the chain drives 3 action dims
    x_t[0, :, 5:] = 0.0
    return obs, x_t, torch.tensor([0.7, 0.3])


def attention_probs(policy: Pi05Policy, emb: EmbodimentBatch, seed: int = 1) -> tuple[list[torch.Tensor], torch.Tensor]:
    obs, x_t, time = make_inputs(policy, seed)
    with torch.no_grad():
        return forward_with_attention(policy, obs, x_t, time, emb)


def kt_block(policy: Pi05Policy, probs: torch.Tensor) -> torch.Tensor:
    """[b, h, Q, K] -> [b, h, J, T, J, T] KT->KT block (joint-major tokens, T per joint)."""
    t = policy.morphology.tokens_per_joint
    n = 5 * t
    return probs[:, :, -n:, -n:].unflatten(-1, (5, t)).unflatten(-3, (5, t))


def non_neighbours(emb: EmbodimentBatch) -> torch.Tensor:
    """[b, J, J] real joint pairs that are neither equal nor adjacent."""
    real = emb.joint_mask[:, :, None] & emb.joint_mask[:, None, :]
    return real & (emb.spd != 0) & (emb.spd != 1)


@pytest.mark.parametrize("topology", ["full", "mix"])
def test_hard_masks_zero_non_neighbour_kt_attention(topology):
    emb = embodiments()
    policy = make_policy(topology=topology, aux_tokens=1)
    probs, _ = attention_probs(policy, emb)
    far = non_neighbours(emb)[:, None, :, None, :, None].expand(-1, 4, -1, 2, -1, 2)  # heads 4, T = 2
    for layer, p in enumerate(probs):
        block = kt_block(policy, p)
        if topology == "full" or layer % 2 == 0:
            assert torch.equal(block[far], torch.zeros_like(block[far])), f"layer {layer}"
        else:
            assert (block[far] > 0).any(), f"layer {layer} should attend globally"
        neighbour_pairs = (
            ~far & emb.joint_mask[:, None, :, None, None, None] & emb.joint_mask[:, None, None, None, :, None]
        )
        assert (block[neighbour_pairs] > 0).all()


def test_one_soft_table_entry_moves_exactly_the_pairs_at_its_distance():
    emb = embodiments()
    policy = make_policy(topology="soft", topology_init="linear", spd_max=4)
    before, _ = attention_probs(policy, emb)
    layer, distance, delta = 2, 2, 0.5
    with torch.no_grad():
        policy.morphology.topology.table[layer, 0, distance] += delta
    after, _ = attention_probs(policy, emb)
    for earlier in range(layer):
        assert torch.equal(before[earlier], after[earlier])
    n = 5  # KT tokens (T = 1), the last n rows and columns
    for sample in range(B):
        valid = emb.joint_mask[sample]
        rows = before[layer][sample, :, -n:][:, valid]  # [h, J_real, K]
        keys = rows[0, 0] > 0  # every real key (valid prefix, actions, real joints)
        log_change = after[layer][sample, :, -n:][:, valid].log() - rows.log()
        shift = log_change - log_change[..., :1]  # minus a prefix key's change (the row's normaliser)
        expected = torch.zeros_like(shift)
        expected[..., -n:] = delta * (emb.spd[sample][valid] == distance).float()
        torch.testing.assert_close(shift[..., keys], expected[..., keys], atol=2e-4, rtol=0)
        assert bool((emb.spd[sample][valid] == distance).any())


def test_padded_joints_receive_no_attention_and_their_inputs_change_nothing():
    emb = embodiments()
    policy = make_policy(topology="mix", film=True, aux_tokens=1)
    probs, v = attention_probs(policy, emb)
    t = policy.morphology.tokens_per_joint
    padded_columns = slice(-2 * t, None)  # sample 1: joints 3, 4
    for p in probs:
        to_padded = p[1, :, : -2 * t, padded_columns]
        assert torch.equal(to_padded, torch.zeros_like(to_padded))
        own = p[1, :, padded_columns, padded_columns]
        assert torch.equal(own, torch.eye(2 * t).expand_as(own))  # padded rows see only themselves

    changed = EmbodimentBatch(emb.names, emb.joint_mask, emb.adjacency, emb.spd, emb.descriptors.clone())
    changed.descriptors[1, 3:] = 50.0  # FiLM input of the padded joints
    tokens = policy.morphology.tokens

    def noisy_padded_tokens(x_t, batch):
        kt = tokens(x_t, batch)
        return torch.where(policy.morphology.token_valid(batch)[..., None], kt, 1e3 * torch.randn_like(kt))

    policy.morphology.tokens = noisy_padded_tokens
    _, v_changed = attention_probs(policy, changed)
    assert torch.equal(v_changed[1], v[1])


def test_prefix_never_depends_on_the_suffix():
    emb = embodiments()
    policy = make_policy(topology="soft", topology_init="hard", film=True)
    probs_a, _ = attention_probs(policy, emb, seed=1)
    obs, _, _ = make_inputs(policy, seed=1)
    other = make_inputs(policy, seed=5)
    with torch.no_grad():
        probs_b, _ = forward_with_attention(policy, obs, other[1], other[2], emb)
    prefix = probs_a[0].shape[-1] - policy.config.horizon - 5
    for a, b in zip(probs_a, probs_b, strict=True):
        assert torch.equal(a[:, :, :prefix], b[:, :, :prefix])
        assert torch.equal(a[:, :, :prefix, prefix:], torch.zeros_like(a[:, :, :prefix, prefix:]))


def test_sampling_with_the_prefix_cache_matches_the_training_forward():
    emb = embodiments()
    policy = make_policy(topology="mix", film=True, aux_tokens=1, chunks=2)
    obs, x_t, _ = make_inputs(policy)
    with torch.no_grad():
        sampled = policy.sample_actions(obs, emb, noise=x_t, num_steps=1)
        expected = x_t - policy.forward_velocity(obs, x_t, torch.ones(B), emb)
    torch.testing.assert_close(sampled, expected, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("kt_attend_actions", [True, False])
def test_kt_attend_actions_switch(kt_attend_actions):
    emb = embodiments()
    policy = make_policy(topology="full", kt_attend_actions=kt_attend_actions)
    probs, _ = attention_probs(policy, emb)
    h = policy.config.horizon
    for p in probs:
        kt_to_actions = p[0, :, -5:, -5 - h : -5]
        assert bool((kt_to_actions > 0).all()) is kt_attend_actions
        assert bool((kt_to_actions > 0).any()) is kt_attend_actions


def zero_init_comparison(policy: Pi05Policy, vanilla: Pi05Policy, emb: EmbodimentBatch) -> tuple[float, float]:
    """(relative L2 change of the velocity vs vanilla, mean attention share of action rows on KT keys)."""
    probs, v = attention_probs(policy, emb)
    obs, x_t, time = make_inputs(vanilla)
    with torch.no_grad():
        v_vanilla = vanilla.forward_velocity(obs, x_t, time)
    h, n = policy.config.horizon, policy.morphology.num_tokens(5)
    share = torch.stack([p[:, :, -h - n : -n, -n:].sum(-1).mean() for p in probs]).mean()
    return float((v - v_vanilla).norm() / v_vanilla.norm()), float(share)


def test_zero_initialised_morphology_changes_actions_only_through_the_kt_attention_share():
    emb = embodiments()
    torch.manual_seed(0)
    vanilla = open_gates(Pi05Policy(get_config("tiny")))
    policy = make_policy(randomise_morphology=False, topology="mix", film=True)
    missing, unexpected = policy.load_state_dict(vanilla.state_dict(), strict=False)
    assert not unexpected and missing and all(k.startswith("morphology.") for k in missing)

    kt = policy.morphology.tokens(make_inputs(policy)[1], emb)
    assert torch.equal(kt, torch.zeros_like(kt))  # every added module starts at zero
    relative_change, share = zero_init_comparison(policy, vanilla, emb)
    assert 0 < share < 0.5 and relative_change > 0

    # Blocking the KT keys (their attention share -> 0) gives back the vanilla model.
    token_valid = policy.morphology.token_valid
    policy.morphology.token_valid = lambda batch: torch.zeros_like(token_valid(batch))
    relative_change_blocked, share_blocked = zero_init_comparison(policy, vanilla, emb)
    assert share_blocked == 0 and relative_change_blocked < 1e-5
