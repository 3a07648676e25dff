"""Parity with a real peer: LeRobot 0.6.1's PI05Policy and ours, same weights, same numbers (1e-5, float32).

LeRobot's smallest runnable config is gemma_2b + So400m (~14 GB; the gemma_300m VLM variant does
not run: the projector is fixed at 2048 outputs), so the test builds it at the `lerobot_parity`
preset's sizes (`morphformer.testing.lerobot_peer.lerobot_sizes`) and runs LeRobot's own code
unchanged: `PaliGemmaWithExpertModel`, its per-layer joint attention, masks, RoPE, adaRMS,
`forward` (loss) and `sample_actions` (DynamicCache prefix cache, Euler).
"""

import pytest
import torch

pytest.importorskip("lerobot.policies.pi05.modeling_pi05")

from lerobot.policies.pi05 import modeling_pi05
from lerobot.policies.pi05.configuration_pi05 import PI05Config
from transformers.initialization import no_init_weights

from morphformer.model import Observation, Pi05Policy, get_config
from morphformer.model.convert import lerobot_key, load_pretrained
from morphformer.testing.lerobot_peer import lerobot_config, lerobot_sizes

CONFIG = get_config("lerobot_parity")
B, REAL_DIMS = 2, 7


def test_key_map_covers_every_lerobot_parameter_with_the_same_shape():
    with lerobot_sizes(CONFIG), torch.device("meta"):
        theirs = modeling_pi05.PI05Pytorch(lerobot_config(CONFIG))
        ours = Pi05Policy(CONFIG)
    state = {f"model.{k}": v for k, v in theirs.state_dict().items()}  # PI05Policy's layout
    report = load_pretrained(ours, state)
    assert report.newly_initialised == ()
    assert sorted(report.discarded) == [
        "model.paligemma_with_expert.gemma_expert.lm_head.weight",
        "model.paligemma_with_expert.paligemma.lm_head.weight",
    ]
    assert len(report.loaded) == len(ours.state_dict())


def test_key_map_loads_the_full_size_lerobot_pi05_layout():
    """lerobot/pi05_base's layout and shapes (LeRobot's default PI05Config) into our `pi05` preset, on meta."""
    with torch.device("meta"):
        theirs = modeling_pi05.PI05Pytorch(PI05Config(device="cpu"))
        ours = Pi05Policy(get_config("pi05"))
    report = load_pretrained(ours, {f"model.{k}": v for k, v in theirs.state_dict().items()})
    assert report.newly_initialised == () and len(report.discarded) == 2


def fill_random_(model: torch.nn.Module) -> None:
    """Seeded random weights for every parameter, including the norms and adaRMS layers (zero at
    init, which would gate the expert's residual branches shut). Vocabulary-sized matrices get rows
    drawn from 4,096 random ones (drawing 257,152 x 2,048 normals would dominate the test's time)."""
    g = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for name, param in model.named_parameters():
            if param.shape[0] == CONFIG.vocab_size:
                rows = torch.randn(4096, param.shape[1], generator=g) * 0.02
                param.copy_(rows[torch.randint(0, 4096, (param.shape[0],), generator=g)])
            elif param.ndim == 1:  # biases, norm weights; SigLIP's LayerNorms scale by w (not 1 + w)
                layer_norm = "vision_tower" in name and "norm" in name and name.endswith(".weight")
                param.normal_(0.0, 0.1, generator=g).add_(1.0 if layer_norm else 0.0)
            else:
                param.normal_(0.0, param[0].numel() ** -0.5, generator=g)


@pytest.fixture(scope="module")
def models():
    """(LeRobot's PI05Policy with random weights, ours sharing its tensors)."""
    with lerobot_sizes(CONFIG), no_init_weights():
        theirs = modeling_pi05.PI05Policy(lerobot_config(CONFIG)).eval()
    fill_random_(theirs)
    with torch.device("meta"):
        ours = Pi05Policy(CONFIG)
    report = load_pretrained(ours, theirs.state_dict())
    assert report.newly_initialised == ()
    yield theirs.model, ours.eval()


def inputs():
    g = torch.Generator().manual_seed(1)
    s, h = CONFIG.vision.image_size, CONFIG.horizon
    images = [torch.rand(B, 3, s, s, generator=g) * 2 - 1 for _ in range(2)]
    image_masks = [torch.ones(B, dtype=torch.bool), torch.tensor([True, False])]
    tokens = torch.randint(0, CONFIG.vocab_size, (B, 6), generator=g)
    token_mask = torch.ones(B, 6, dtype=torch.bool)
    token_mask[1, 4:] = False
    actions, noise = torch.randn(B, h, 32, generator=g), torch.randn(B, h, 32, generator=g)
    obs = Observation(
        dict(zip("ab", images, strict=True)), dict(zip("ab", image_masks, strict=True)), tokens, token_mask
    )
    return (images, image_masks, tokens, token_mask), obs, actions, noise


def test_flow_matching_loss_matches_lerobot(models):
    theirs, ours = models
    lerobot_inputs, obs, actions, noise = inputs()
    time = torch.tensor([0.3, 0.9])
    dims = torch.zeros(B, 32, dtype=torch.bool)
    dims[:, :REAL_DIMS] = True
    with torch.no_grad():
        per_element = theirs.forward(*lerobot_inputs, actions, noise, time)  # [b, H, 32]
        loss = ours.compute_loss(obs, actions, dims, noise=noise, time=time)
    # PI05Policy.forward(reduction="none") truncates to the real action dims, then averages
    torch.testing.assert_close(loss, per_element[..., :REAL_DIMS].mean(dim=(1, 2)), rtol=1e-5, atol=1e-5)


def test_sampled_actions_match_lerobot(models):
    theirs, ours = models
    lerobot_inputs, obs, _, noise = inputs()
    with torch.no_grad():
        expected = theirs.sample_actions(*lerobot_inputs, noise=noise, num_steps=10)
        actions = ours.sample_actions(obs, noise=noise, num_steps=10)
    torch.testing.assert_close(actions, expected, rtol=1e-5, atol=1e-5)
    # not vacuous: the images reach the actions
    other = Observation({k: -v for k, v in obs.images.items()}, obs.image_masks, obs.tokens, obs.token_mask)
    assert (ours.sample_actions(other, noise=noise) - actions).abs().max() > 1e-3


def test_gradients_match_lerobot(models):
    """Training equivalence: the same loss gives the same gradients, through the expert and, via
    the prefix's keys/values, into the VLM (a few tensors only; the rest stays frozen)."""
    theirs, ours = models
    ours_by_lerobot_name = {lerobot_key(k).removeprefix("model."): p for k, p in ours.named_parameters()}
    names = [
        "action_in_proj.weight",
        "time_mlp_in.weight",
        "paligemma_with_expert.gemma_expert.model.layers.0.input_layernorm.dense.weight",
        "paligemma_with_expert.gemma_expert.model.layers.1.mlp.down_proj.weight",
        "paligemma_with_expert.paligemma.model.language_model.layers.0.mlp.up_proj.weight",
        "paligemma_with_expert.paligemma.model.vision_tower.vision_model.encoder.layers.1.self_attn.v_proj.weight",
    ]
    lerobot_inputs, obs, actions, noise = inputs()
    time = torch.tensor([0.3, 0.9])
    theirs_params = dict(theirs.named_parameters())
    for model in (theirs, ours):
        model.requires_grad_(False)
    for name in names:
        theirs_params[name].requires_grad_(True)
        ours_by_lerobot_name[name].requires_grad_(True)
    try:
        theirs.forward(*lerobot_inputs, actions, noise, time).mean().backward()
        ours.compute_loss(obs, actions, torch.ones(B, 32, dtype=torch.bool), noise=noise, time=time).mean().backward()
        for name in names:
            expected = theirs_params[name].grad
            assert expected.abs().max() > 0, name
            torch.testing.assert_close(ours_by_lerobot_name[name].grad, expected, rtol=1e-5, atol=1e-6, msg=name)
    finally:
        for model in (theirs, ours):
            model.requires_grad_(False).zero_grad(set_to_none=True)
