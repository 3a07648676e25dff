"""`kt_gate`: a morphology variant added to a trained base starts as exactly the base.

The base is a vanilla tiny policy with every parameter randomised (a stand-in for trained
weights). Each variant of `MORPHOLOGY_VARIANTS`, built with `kt_gate=True`, takes the base's
weights and its own fresh (zero-initialised) morphology modules: its sampled actions equal the
base's to 1e-6. Without the gate the same variants do not (the action tokens' one softmax then
shares its mass with the kinematic tokens), and once the gate opens the tokens reach the actions.
"""

import dataclasses

import pytest
import torch
from test_mask_semantics import embodiments, make_inputs

from morphformer.model import Pi05Policy, get_config
from morphformer.model.configuration import MORPHOLOGY_VARIANTS

VARIANTS = [name for name in MORPHOLOGY_VARIANTS if name != "baseline"]


def trained_base() -> Pi05Policy:
    torch.manual_seed(0)
    base = Pi05Policy(get_config("tiny"))
    with torch.no_grad():
        for param in base.parameters():
            param.normal_(0.0, 0.2)
    return base.eval()


def variant_from(base: Pi05Policy, variant: str, kt_gate: bool) -> Pi05Policy:
    morphology = dataclasses.replace(MORPHOLOGY_VARIANTS[variant], kt_gate=kt_gate)
    torch.manual_seed(1)
    policy = Pi05Policy(base.config.replace(morphology=morphology))
    missing, unexpected = policy.load_state_dict(base.state_dict(), strict=False)
    assert not unexpected and all(key.startswith("morphology.") for key in missing)
    return policy.eval()


def sampled(policy: Pi05Policy) -> torch.Tensor:
    obs, noise, _ = make_inputs(policy)
    with torch.no_grad():
        return policy.sample_actions(obs, embodiments(), noise=noise, num_steps=3)


@pytest.mark.parametrize("variant", VARIANTS)
def test_gated_variant_samples_the_base_actions_at_step_0(variant):
    base = trained_base()
    expected = sampled(base)
    assert torch.allclose(sampled(variant_from(base, variant, kt_gate=True)), expected, atol=1e-6, rtol=0)


def test_without_the_gate_the_tokens_shift_the_actions():
    base = trained_base()
    assert not torch.allclose(sampled(variant_from(base, "kt", kt_gate=False)), sampled(base), atol=1e-4)


def test_an_open_gate_lets_the_tokens_reach_the_actions():
    base = trained_base()
    policy = variant_from(base, "kt_mix_film", kt_gate=True)
    with torch.no_grad():
        for param in policy.morphology.parameters():
            param.normal_(0.0, 0.3)
    assert not torch.allclose(sampled(policy), sampled(base), atol=1e-4)


def test_the_gate_gets_a_gradient_at_step_0():
    """Zero-init, yet trainable: the loss's gradient reaches the gates before anything else moves."""
    policy = variant_from(trained_base(), "kt", kt_gate=True).train()
    obs, x_t, time = make_inputs(policy)
    velocity = policy.forward_velocity(obs, x_t, time, embodiments())
    velocity.square().mean().backward()
    assert policy.morphology.readout_gate.grad.abs().sum() > 0
