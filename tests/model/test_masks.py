"""The mask builder: pi0.5's base mask, the KT block, padding, and sampling rows
(docs/design/morphology.md, "Attention mask")."""

import pytest
import torch
import torch.nn.functional as F
from hypothesis import given, settings
from hypothesis import strategies as st

from morphformer.embodiment import load_embodiment
from morphformer.embodiment.core import EmbodimentBatch
from morphformer.model.configuration import MorphologyConfig
from morphformer.model.masks import attention_masks, prefix_mask
from morphformer.model.morphology import Morphology
from morphformer.model.topology import blocked_value

H = 3  # action tokens


def chain_batch(num_joints: list[int], max_joints: int) -> EmbodimentBatch:
    """Chains 0 - 1 - ... - (n-1), padded to max_joints."""
    b = len(num_joints)
    joint_mask = torch.zeros(b, max_joints, dtype=torch.bool)
    spd = torch.full((b, max_joints, max_joints), -1)
    for i, n in enumerate(num_joints):
        joint_mask[i, :n] = True
        index = torch.arange(n)
        spd[i, :n, :n] = (index[:, None] - index[None, :]).abs()
    return EmbodimentBatch(("chain",) * b, joint_mask, spd == 1, spd, torch.randn(b, max_joints, 12))


def open_keys(mask: torch.Tensor) -> torch.Tensor:
    """[b, h, Q, K] additive mask -> bool, True where a query may attend."""
    return mask > blocked_value(mask.dtype) / 2


def build(kind: str, prefix_mask, emb, aux_tokens=0, chunks=1, kt_attend_actions=True, queries="all", **extra):
    config = MorphologyConfig(kinematic_tokens=True, topology=kind, aux_tokens=aux_tokens, chunks=chunks, **extra)
    morphology = Morphology(config, horizon=4, width=8, num_layers=4, num_heads=2)
    kt_valid = morphology.token_valid(emb)
    biases = morphology.layer_biases(emb, torch.float32)
    return attention_masks(
        prefix_mask,
        num_actions=H,
        kt_valid=kt_valid,
        kt_biases=biases,
        kt_attend_actions=kt_attend_actions,
        queries=queries,
        dtype=torch.float32,
    )


def openpi_mask(input_mask: torch.Tensor, ar_mask: torch.Tensor) -> torch.Tensor:
    """openpi's make_attn_mask semantics: a token sees keys whose cumulative ar index is <= its own."""
    cumsum = torch.cumsum(ar_mask.long(), dim=-1)
    attn = cumsum[:, None, :] <= cumsum[:, :, None]
    return attn & input_mask[:, None, :] & input_mask[:, :, None]


def test_vanilla_mask_is_the_pi05_prefix_lm_mask():
    prefix_mask = torch.tensor([[1, 1, 1, 0], [1, 1, 1, 1]], dtype=torch.bool)
    no_kt = dict(kt_valid=None, kt_biases=[None] * 3, kt_attend_actions=True)
    masks = attention_masks(prefix_mask, num_actions=H, **no_kt, queries="all", dtype=torch.float32)
    input_mask = torch.cat([prefix_mask, torch.ones(2, H, dtype=torch.bool)], 1)
    ar_mask = torch.tensor([[0] * 4 + [1] + [0] * (H - 1)] * 2)
    expected = openpi_mask(input_mask, ar_mask)
    got = open_keys(masks[0])[:, 0]
    valid_rows = input_mask[:, :, None].expand_as(got)
    assert torch.equal(got[valid_rows], expected[valid_rows])
    assert masks[0] is masks[1] is masks[2]


@pytest.mark.parametrize("dtype", [torch.bfloat16, torch.float32])
def test_prefix_pass_mask_is_the_prefix_block_of_the_whole_mask(dtype):
    prefix = torch.tensor([[1, 1, 1, 0], [1, 0, 1, 1]], dtype=torch.bool)
    whole = build("mix", prefix, chain_batch([2, 3], 3))[0]
    assert torch.equal(prefix_mask(prefix, torch.float32), whole[:, :, :4, :4])
    assert prefix_mask(prefix, dtype).dtype == dtype


def test_prefix_never_attends_to_suffix():
    emb = chain_batch([3], 3)
    mask = open_keys(build("full", torch.ones(1, 2, dtype=torch.bool), emb)[0])[0, 0]
    assert mask[:2, :2].all() and not mask[:2, 2:].any()


def test_actions_attend_prefix_and_every_suffix_token():
    emb = chain_batch([3], 3)
    mask = open_keys(build("full", torch.ones(1, 2, dtype=torch.bool), emb)[0])[0, 0]
    assert mask[2 : 2 + H].all()


@pytest.mark.parametrize("kt_attend_actions", [True, False])
def test_kt_rows_see_prefix_actions_by_switch_and_kt_block(kt_attend_actions):
    emb = chain_batch([3], 3)
    mask = open_keys(build("none", torch.ones(1, 2, dtype=torch.bool), emb, kt_attend_actions=kt_attend_actions)[0])
    kt_rows = mask[0, 0, 2 + H :]
    assert kt_rows[:, :2].all()
    to_actions = kt_rows[:, 2 : 2 + H]
    assert bool(to_actions.all()) is kt_attend_actions and bool(to_actions.any()) is kt_attend_actions
    assert kt_rows[:, 2 + H :].all()


def test_full_mask_blocks_non_neighbours_on_every_layer():
    emb = chain_batch([4], 4)
    masks = build("full", torch.ones(1, 2, dtype=torch.bool), emb)
    neighbours = emb.adjacency[0] | torch.eye(4, dtype=torch.bool)
    for mask in masks:
        assert torch.equal(open_keys(mask)[0, 0, -4:, -4:], neighbours)
    assert len({id(m) for m in masks}) == 1


def test_mix_mask_is_hard_on_even_layers_and_open_on_odd():
    emb = chain_batch([4], 4)
    masks = build("mix", torch.ones(1, 2, dtype=torch.bool), emb)
    neighbours = emb.adjacency[0] | torch.eye(4, dtype=torch.bool)
    for layer, mask in enumerate(masks):
        expected = neighbours if layer % 2 == 0 else torch.ones(4, 4, dtype=torch.bool)
        assert torch.equal(open_keys(mask)[0, 0, -4:, -4:], expected)
    assert masks[0] is masks[2] and masks[1] is masks[3] and masks[0] is not masks[1]


def test_kt_block_tokens_follow_their_joint_with_chunks_and_aux_tokens():
    emb = chain_batch([3], 3)
    mask = open_keys(build("full", torch.ones(1, 2, dtype=torch.bool), emb, aux_tokens=1, chunks=2)[0])[0, 0]
    per_joint = 2 * 2  # G * (1 + M), joint-major
    joint_of_token = torch.arange(3 * per_joint) // per_joint
    expected = (joint_of_token[:, None] - joint_of_token[None, :]).abs() <= 1
    assert torch.equal(mask[-3 * per_joint :, -3 * per_joint :], expected)


def test_soft_bias_lands_in_kt_block_only():
    emb = chain_batch([3], 3)
    masks = build("soft", torch.ones(1, 2, dtype=torch.bool), emb, topology_init="linear", spd_max=2)
    mask = masks[0][0, 0]
    assert (mask[:, : 2 + H][open_keys(masks[0])[0, 0, :, : 2 + H]] == 0).all()
    block = mask[-3:, -3:]
    assert torch.allclose(block, torch.tensor([[0.0, 0.0, -3.0], [0.0, 0.0, 0.0], [-3.0, 0.0, 0.0]]))


@pytest.mark.parametrize("kind", ["none", "full", "mix", "soft", "adj_v1_0", "adj_v2_0"])
def test_padded_joints_are_blocked_keys_and_rows_stay_finite(kind):
    emb = chain_batch([2, 4], 4)  # first embodiment: joints 2, 3 padded
    prefix_mask = torch.tensor([[1, 1, 0], [1, 1, 1]], dtype=torch.bool)
    extra = {"topology_init": "hard"} if kind != "none" else {}
    masks = build(kind, prefix_mask, emb, **extra)
    q, k, v = torch.randn(3, 2, 2, masks[0].shape[-1], 8).unbind(0)
    for mask in masks:
        keys = open_keys(mask)
        real_rows = torch.ones(mask.shape[-2], dtype=torch.bool)
        real_rows[[2, mask.shape[-2] - 2, mask.shape[-2] - 1]] = False  # padded prefix token, padded joints
        assert not keys[0, :, real_rows][..., -2:].any()  # nobody real attends to padded joints
        assert not keys[0, :, real_rows][..., 2].any()  # ... or to the padded prefix token
        assert torch.isfinite(F.scaled_dot_product_attention(q, k, v, attn_mask=mask)).all()
        weights = torch.softmax(q @ k.transpose(-1, -2) / 8**0.5 + mask, dim=-1)
        assert torch.equal(weights[~keys.expand_as(weights)], torch.zeros(int((~keys.expand_as(weights)).sum())))


@pytest.mark.parametrize("kind", ["none", "full", "mix", "soft", "adj_v1_1"])
@pytest.mark.parametrize("kt_attend_actions", [True, False])
def test_suffix_queries_are_the_suffix_rows_of_all_queries(kind, kt_attend_actions):
    emb = chain_batch([2, 3], 3)
    prefix_mask = torch.tensor([[1, 1, 1, 0], [1, 0, 1, 1]], dtype=torch.bool)
    every = build(kind, prefix_mask, emb, kt_attend_actions=kt_attend_actions)
    suffix = build(kind, prefix_mask, emb, kt_attend_actions=kt_attend_actions, queries="suffix")
    for full_mask, suffix_mask in zip(every, suffix, strict=True):
        assert torch.equal(full_mask[:, :, 4:], suffix_mask)


def test_soft_per_head_bias_gives_per_head_masks():
    emb = chain_batch([3], 3)
    masks = build("soft", torch.ones(1, 2, dtype=torch.bool), emb, soft_per_head=True, topology_init="hard")
    assert masks[0].shape == (1, 2, 2 + H + 3, 2 + H + 3)


@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16, torch.float32])
def test_blocked_value_survives_addition_in_low_precision(dtype):
    blocked = torch.tensor(blocked_value(dtype), dtype=dtype)
    assert torch.isfinite(blocked + blocked) and torch.isfinite(blocked - 1e3)
    assert torch.softmax(torch.stack([torch.zeros((), dtype=dtype), blocked + blocked]).float(), 0)[1] == 0


def test_soft_bias_gradient_reaches_the_table():
    emb = chain_batch([3], 3)
    config = MorphologyConfig(kinematic_tokens=True, topology="soft", topology_init="zero")
    morphology = Morphology(config, horizon=4, width=8, num_layers=2, num_heads=2)
    kt_valid = morphology.token_valid(emb)
    biases = morphology.layer_biases(emb, torch.float32)
    masks = attention_masks(
        torch.ones(1, 2, dtype=torch.bool),
        num_actions=H,
        kt_valid=kt_valid,
        kt_biases=biases,
        kt_attend_actions=True,
        queries="all",
        dtype=torch.float32,
    )
    q = torch.randn(1, 2, masks[0].shape[-1], 8)
    F.scaled_dot_product_attention(q, q, q, attn_mask=masks[1]).square().sum().backward()
    assert morphology.topology.table.grad[1].abs().sum() > 0 and morphology.topology.table.grad[0].abs().sum() == 0


def test_full_mask_follows_a_built_in_robots_kinematic_tree():
    g1 = load_embodiment("g1_dex1")  # two arms on a fixed torso: joined only through a virtual root
    emb = EmbodimentBatch.from_embodiments([g1, load_embodiment("panda")])
    masks = build("full", torch.ones(2, 2, dtype=torch.bool), emb)
    kt = open_keys(masks[0])[:, 0, -emb.max_joints :, -emb.max_joints :]
    for i, robot in enumerate((g1, load_embodiment("panda"))):
        n = robot.num_joints
        assert torch.equal(kt[i, :n, :n], torch.from_numpy(robot.adjacency) | torch.eye(n, dtype=torch.bool))
    left, right = g1.joint_names.index("left_shoulder_pitch_joint"), g1.joint_names.index("right_shoulder_pitch_joint")
    assert not kt[0, left, right]


@settings(max_examples=25, deadline=None)
@given(
    kind=st.sampled_from(["none", "full", "mix", "soft", "adj_v1_0", "adj_v1_1", "adj_v2_0"]),
    joints=st.lists(st.integers(1, 4), min_size=1, max_size=3),
    prefix_valid=st.lists(st.integers(1, 3), min_size=3, max_size=3),
    aux_tokens=st.integers(0, 1),
    kt_attend_actions=st.booleans(),
)
def test_mask_invariants_hold_for_any_batch(kind, joints, prefix_valid, aux_tokens, kt_attend_actions):
    b, max_joints = len(joints), max(joints)
    emb = chain_batch(joints, max_joints)
    prefix_mask = torch.arange(3)[None] < torch.tensor(prefix_valid[:b])[:, None]
    extra = {"topology_init": "hard"} if kind != "none" else {}
    args = dict(aux_tokens=aux_tokens, kt_attend_actions=kt_attend_actions, **extra)
    every = build(kind, prefix_mask, emb, **args)
    suffix = build(kind, prefix_mask, emb, queries="suffix", **args)
    per_joint = 1 + aux_tokens
    kt_valid = emb.joint_mask.repeat_interleave(per_joint, dim=1)
    key_valid = torch.cat([prefix_mask, torch.ones(b, H, dtype=torch.bool), kt_valid], dim=1)
    joint = torch.arange(max_joints * per_joint) // per_joint
    neighbours = (emb.spd[:, joint][:, :, joint] >= 0) & (emb.spd[:, joint][:, :, joint] <= 1)
    for layer, (full_mask, suffix_mask) in enumerate(zip(every, suffix, strict=True)):
        assert torch.equal(full_mask[:, :, 3:], suffix_mask)
        keys = open_keys(full_mask)
        assert keys.any(-1).all()  # no fully blocked row
        blocked_keys = ~key_valid[:, None, None, :] & ~torch.eye(key_valid.shape[1], dtype=torch.bool)
        assert not (keys & blocked_keys).any()  # padded keys are seen by nobody but themselves
        assert not keys[:, :, :3, 3:].any()  # prefix never sees the suffix
        kt_block = keys[:, 0, -len(joint) :, -len(joint) :]
        real_pairs = kt_valid[:, :, None] & kt_valid[:, None, :]
        if kind == "full" or (kind == "mix" and layer % 2 == 0):
            assert torch.equal(kt_block & real_pairs, neighbours & real_pairs)
        else:
            assert torch.equal(kt_block & real_pairs, real_pairs)
