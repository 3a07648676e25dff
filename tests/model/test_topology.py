"""Topology biases B^(l)_ij: Full/Mix hard masks, SPD Soft-Mask tables, Adj-SoftMask v1.0/v1.1/v2.0."""

import math

import pytest
import torch

from morphformer.embodiment.core import EmbodimentBatch
from morphformer.errors import ConfigError
from morphformer.model.configuration import MorphologyConfig
from morphformer.model.morphology import Morphology
from morphformer.model.topology import SpdSoftBias, blocked_value, hard_mask_bias

LAYERS, HEADS = 4, 2


def two_arm_tree() -> EmbodimentBatch:
    """Joints 0-1-2 (left arm) and 3-4 (right arm) on a virtual root (0 and 3 two hops apart), joint 5 detached."""
    spd = torch.tensor(
        [
            [0, 1, 2, 2, 3, -1],
            [1, 0, 1, 3, 4, -1],
            [2, 1, 0, 4, 5, -1],
            [2, 3, 4, 0, 1, -1],
            [3, 4, 5, 1, 0, -1],
            [-1, -1, -1, -1, -1, 0],
        ]
    )[None]
    return EmbodimentBatch(("tree",), torch.ones(1, 6, dtype=torch.bool), spd == 1, spd, torch.zeros(1, 6, 12))


def morphology(**fields) -> Morphology:
    config = MorphologyConfig(kinematic_tokens=True, **fields)
    return Morphology(config, horizon=4, width=8, num_layers=LAYERS, num_heads=HEADS)


def test_hard_mask_opens_self_and_edges_only():
    emb = two_arm_tree()
    bias = hard_mask_bias(emb.adjacency, torch.float32)[0, 0]
    open_pairs = bias == 0
    assert torch.equal(open_pairs, (emb.spd[0] == 0) | (emb.spd[0] == 1))
    assert (bias[~open_pairs] == blocked_value(torch.float32)).all()


@pytest.mark.parametrize(
    ("init", "expected_layer0", "expected_layer1"),
    [
        ("zero", [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]),
        ("hard", [0, 0, -3, -3, -3, -3], [0, 0, -3, -3, -3, -3]),
        ("mix", [0, 0, -3, -3, -3, -3], [0, 0, 0, 0, 0, 0]),
        ("linear", [0, 0, -1, -2, -3, -3], [0, 0, -1, -2, -3, -3]),
    ],
)
def test_spd_table_inits(init, expected_layer0, expected_layer1):
    table = SpdSoftBias(LAYERS, HEADS, spd_max=4, init=init).table  # entries d = 0..4, unreachable
    assert torch.allclose(table[0, 0], torch.tensor(expected_layer0, dtype=torch.float32))
    assert torch.allclose(table[1, 1], torch.tensor(expected_layer1, dtype=torch.float32))
    assert torch.equal(table[:, 0], table[:, 1])  # per-head tables start equal


def test_spd_bias_indexes_distance_clamped_at_dmax_and_unreachable_bucket():
    emb = two_arm_tree()
    soft = SpdSoftBias(LAYERS, 1, spd_max=3, init="zero")
    with torch.no_grad():
        soft.table.copy_(torch.arange(LAYERS * 5, dtype=torch.float32).reshape(LAYERS, 1, 5))
    bias = soft(emb.spd)  # [L, b, 1, J, J]
    assert bias.shape == (LAYERS, 1, 1, 6, 6)
    spd = emb.spd[0]
    expected_bucket = torch.where(spd < 0, 4, spd.clamp(max=3))
    for layer in range(LAYERS):
        assert torch.equal(bias[layer, 0, 0], (layer * 5 + expected_bucket).float())


def test_changing_one_table_entry_changes_exactly_the_pairs_at_that_distance():
    emb = two_arm_tree()
    m = morphology(topology="soft", topology_init="hard", soft_per_head=True)
    before = [b.clone() for b in m.layer_biases(emb, torch.float32)]
    with torch.no_grad():
        m.topology.table[2, 1, 2] += 1.0  # layer 2, head 1, distance 2
    after = m.layer_biases(emb, torch.float32)
    for layer in range(LAYERS):
        changed = after[layer] != before[layer]  # [b, h, N, N] (N = J here)
        if layer != 2:
            assert not changed.any()
            continue
        assert not changed[:, 0].any()
        assert torch.equal(changed[0, 1], emb.spd[0] == 2)


@pytest.mark.parametrize("kind", ["adj_v1_0", "adj_v1_1", "adj_v2_0"])
def test_adj_soft_zero_init_is_near_no_mask_and_hard_init_near_hard_mask(kind):
    emb = two_arm_tree()
    neighbours = (emb.spd[0] == 0) | (emb.spd[0] == 1)
    for init, low, high in (("zero", -math.exp(-4) - 1e-6, 0.0), ("hard", -math.inf, -50.0)):
        bias = morphology(topology=kind, topology_init=init).layer_biases(emb, torch.float32)
        for layer_bias in bias:
            assert (layer_bias[0, 0][neighbours] == 0).all()
            far = layer_bias[0, 0][~neighbours]
            assert ((far >= low) & (far <= high)).all()


def test_adj_v1_strength_is_capped_at_theta_max():
    emb = two_arm_tree()
    m = morphology(topology="adj_v1_1", topology_init="zero", adj_theta_max=2.0)
    with torch.no_grad():
        m.topology.theta.fill_(10.0)
    bias = m.layer_biases(emb, torch.float32)[0][0, 0]
    assert torch.allclose(bias[0, 2], torch.tensor(-math.exp(2.0)))


def test_adj_v1_0_has_one_theta_per_joint_pair():
    emb = two_arm_tree()
    m = morphology(topology="adj_v1_0", topology_init="hard")
    with torch.no_grad():
        m.topology.theta[1, 0, 0, 2] = 0.0  # layer 1, pair (0, 2) only: s = 1
    biases = m.layer_biases(emb, torch.float32)
    assert biases[1][0, 0, 0, 2] == -1.0 and biases[1][0, 0, 2, 0] < -50 and biases[0][0, 0, 0, 2] < -50


def test_adj_v2_0_bias_is_minus_theta_on_non_neighbours():
    emb = two_arm_tree()
    m = morphology(topology="adj_v2_0", topology_init="zero")
    with torch.no_grad():
        m.topology.theta[3].fill_(0.7)
    bias = m.layer_biases(emb, torch.float32)[3][0, 0]
    neighbours = (emb.spd[0] == 0) | (emb.spd[0] == 1)
    assert torch.allclose(bias, torch.where(neighbours, 0.0, -0.7))


def test_layer_biases_expand_joints_to_their_contiguous_tokens():
    emb = two_arm_tree()
    m = morphology(topology="soft", topology_init="linear", chunks=2, aux_tokens=2)
    bias = m.layer_biases(emb, torch.float32)[0][0, 0]  # [N, N], N = 6 * 2 * 3
    joint = torch.arange(36) // 6
    joint_bias = m.topology(emb.spd)[0, 0, 0]
    assert torch.equal(bias, joint_bias[joint][:, joint])


def test_hard_kinds_have_no_parameters_and_learned_kinds_do():
    assert morphology(topology="mix").topology is None
    assert morphology(topology="full").topology is None
    assert sum(p.numel() for p in morphology(topology="soft", spd_max=8).topology.parameters()) == LAYERS * 10
    per_head = morphology(topology="soft", spd_max=8, soft_per_head=True).topology
    assert sum(p.numel() for p in per_head.parameters()) == LAYERS * HEADS * 10
    assert sum(p.numel() for p in morphology(topology="adj_v1_1").topology.parameters()) == LAYERS
    assert sum(p.numel() for p in morphology(topology="adj_v1_0").topology.parameters()) == LAYERS * 32 * 32


def test_soft_options_are_rejected_for_other_kinds():
    with pytest.raises(ConfigError, match="soft_per_head"):
        MorphologyConfig(kinematic_tokens=True, topology="mix", soft_per_head=True)
    with pytest.raises(ConfigError, match="topology_init"):
        MorphologyConfig(kinematic_tokens=True, topology="adj_v2_0", topology_init="linear")
