"""Kinematic tokens b_{j,k} = x_t[:, k*g:(k+1)*g, j], KT/AKT encoders, joint-major order
(docs/design/morphology.md, "Kinematic tokens")."""

import pytest
import torch

from morphformer.embodiment.core import EmbodimentBatch
from morphformer.model.configuration import MorphologyConfig
from morphformer.model.kinematic_tokens import KinematicTokenEncoder
from morphformer.model.morphology import Morphology

H, WIDTH = 8, 16


def batch(num_joints: list[int], max_joints: int) -> EmbodimentBatch:
    b = len(num_joints)
    joint_mask = torch.arange(max_joints)[None] < torch.tensor(num_joints)[:, None]
    spd = torch.full((b, max_joints, max_joints), -1)
    return EmbodimentBatch(("x",) * b, joint_mask, spd == 1, spd, torch.randn(b, max_joints, 12))


def test_chunk_vectors_are_per_joint_slices_of_the_horizon():
    encoder = KinematicTokenEncoder(MorphologyConfig(kinematic_tokens=True, chunks=4), H, WIDTH)
    x_t = torch.randn(2, H, 32)
    chunks = encoder.chunk_vectors(x_t, num_joints=5)  # [b, J, G, g]
    g = H // 4
    for j in (0, 4):
        for k in (0, 3):
            assert torch.equal(chunks[:, j, k], x_t[:, k * g : (k + 1) * g, j])


@pytest.mark.parametrize("encoder", ["linear", "lin_swiglu_lin"])
def test_fresh_encoders_emit_zero_tokens(encoder):
    config = MorphologyConfig(kinematic_tokens=True, encoder=encoder, aux_tokens=2, chunks=2, film=True)
    m = Morphology(config, H, WIDTH, num_layers=2, num_heads=2)
    kt = m.tokens(torch.randn(3, H, 32), batch([4, 4, 4], 4))
    assert kt.shape == (3, 4 * 2 * 3, WIDTH)
    assert torch.equal(kt, torch.zeros_like(kt))


def test_tokens_are_joint_major_with_independent_aux_encoders():
    config = MorphologyConfig(kinematic_tokens=True, aux_tokens=1, chunks=2, chunk_embedding=False)
    m = Morphology(config, H, WIDTH, num_layers=2, num_heads=2)
    final = m.encoder.layers[-1]
    with torch.no_grad():  # slot 0 copies the chunk into dims 0..g-1, slot 1 into dims g..2g-1, negated
        g = H // 2
        final.weight[0, :g] = torch.eye(g)
        final.weight[1, g : 2 * g] = -torch.eye(g)
    x_t = torch.randn(1, H, 32)
    kt = m.tokens(x_t, batch([3], 3))
    for j in range(3):
        for k in range(2):
            chunk = x_t[0, k * g : (k + 1) * g, j]
            base = (j * 2 + k) * 2  # (j * G + k) * (1 + M)
            assert torch.allclose(kt[0, base, :g], chunk) and torch.equal(kt[0, base, g:], torch.zeros(WIDTH - g))
            assert torch.allclose(kt[0, base + 1, g : 2 * g], -chunk)


def test_chunk_embedding_and_slot_biases_tell_a_joints_tokens_apart():
    config = MorphologyConfig(kinematic_tokens=True, aux_tokens=1, chunks=2)
    m = Morphology(config, H, WIDTH, num_layers=2, num_heads=2)
    with torch.no_grad():
        m.encoder.chunk_embedding.copy_(torch.tensor([[1.0], [2.0]]).expand(2, WIDTH))
        m.encoder.layers[-1].bias.copy_(torch.tensor([[10.0], [20.0]]).expand(2, WIDTH))  # per slot
    kt = m.tokens(torch.randn(1, H, 32), batch([2], 2))
    assert kt[0, :, 0].tolist() == [11.0, 21.0, 12.0, 22.0] * 2


def test_one_chunk_has_no_chunk_embedding():
    m = Morphology(MorphologyConfig(kinematic_tokens=True), H, WIDTH, num_layers=2, num_heads=2)
    assert m.encoder.chunk_embedding is None
    assert sum(p.numel() for p in m.parameters()) == H * WIDTH + WIDTH  # Linear(g = H -> d)


def test_tokens_read_only_the_embodiments_joints_and_mark_padded_ones():
    config = MorphologyConfig(kinematic_tokens=True, encoder="lin_swiglu_lin", chunks=2)
    m = Morphology(config, H, WIDTH, num_layers=2, num_heads=2)
    torch.nn.init.normal_(m.encoder.layers[-1].weight)
    emb = batch([2, 3], 3)
    x_t = torch.randn(2, H, 32)
    kt, kt_valid = m.tokens(x_t, emb), m.token_valid(emb)
    assert torch.equal(kt_valid, torch.tensor([[1, 1, 1, 1, 0, 0], [1, 1, 1, 1, 1, 1]], dtype=torch.bool))
    x_other = x_t.clone()
    x_other[:, :, 3:] = torch.randn(2, H, 29)  # action dims beyond J
    assert torch.equal(m.tokens(x_other, emb), kt)
    x_other[:, :, 1] += 1.0  # joint 1 moves only joint 1's tokens
    changed = (m.tokens(x_other, emb) != kt).any(-1)
    assert torch.equal(changed, torch.tensor([[0, 0, 1, 1, 0, 0]] * 2, dtype=torch.bool))


def test_gradients_reach_every_encoder_from_the_zero_init():
    config = MorphologyConfig(kinematic_tokens=True, encoder="lin_swiglu_lin", aux_tokens=1)
    m = Morphology(config, H, WIDTH, num_layers=2, num_heads=2)
    kt = m.tokens(torch.randn(2, H, 32), batch([3, 3], 3))
    (kt * torch.randn_like(kt)).sum().backward()
    final = m.encoder.layers[-1]
    assert (final.weight.grad.flatten(1).abs().sum(1) > 0).all()  # both slots
