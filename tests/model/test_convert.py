"""The checkpoint key map (`morphformer.model.convert`): round trip, LeRobot layouts, errors."""

import pytest
import torch
from safetensors.torch import save_file

from morphformer.errors import CheckpointError
from morphformer.model import Pi05Policy, get_config
from morphformer.model.convert import lerobot_key, load_pretrained


def tiny(variant: str = "baseline", seed: int = 0) -> Pi05Policy:
    torch.manual_seed(seed)
    return Pi05Policy(get_config("tiny", variant))


def lerobot_state(policy: Pi05Policy) -> dict[str, torch.Tensor]:
    """Our weights in LeRobot's PI05Policy layout, with its two LM heads."""
    state = {lerobot_key(k): v.clone() for k, v in policy.state_dict().items()}
    embed = state["model.paligemma_with_expert.paligemma.model.language_model.embed_tokens.weight"]
    state["model.paligemma_with_expert.paligemma.lm_head.weight"] = embed.clone()
    state["model.paligemma_with_expert.gemma_expert.lm_head.weight"] = torch.zeros(embed.shape[0], 64)
    return state


def assert_same_weights(a: Pi05Policy, b: Pi05Policy) -> None:
    sb = b.state_dict()
    for key, value in a.state_dict().items():
        torch.testing.assert_close(value, sb[key], rtol=0, atol=0, msg=key)


def test_lerobot_layout_round_trips_through_a_safetensors_file(tmp_path):
    source, target = tiny(seed=0), tiny(seed=1)
    state = lerobot_state(source)
    state["model.paligemma_with_expert.gemma_expert.model.embed_tokens.weight"] = torch.zeros(512, 64)  # older exports
    save_file(state, tmp_path / "model.safetensors")
    report = load_pretrained(target, tmp_path)  # the directory, as LeRobot saves it
    assert report.newly_initialised == ()
    assert len(report.discarded) == 3
    assert_same_weights(source, target)


def test_openpi_layout_without_model_prefix_and_legacy_names_loads():
    source, target = tiny(seed=0), tiny(seed=1)
    state = {}
    for key, value in lerobot_state(source).items():
        key = key.removeprefix("model.")
        key = key.replace("paligemma.model.language_model.", "paligemma.language_model.model.")  # transformers < 4.52
        key = key.replace("time_mlp_", "action_time_mlp_")  # openpi pi0 names
        state[key] = value
    del state["paligemma_with_expert.paligemma.language_model.model.embed_tokens.weight"]  # only the tied head
    load_pretrained(target, state)
    assert_same_weights(source, target)


def test_our_own_layout_passes_through():
    source, target = tiny("kt_mix_film", seed=0), tiny("kt_mix_film", seed=1)
    report = load_pretrained(target, source.state_dict())
    assert report.newly_initialised == ()
    assert_same_weights(source, target)


def test_morphology_parameters_are_reported_as_newly_initialised():
    target = tiny("kt_mix_film", seed=1)
    report = load_pretrained(target, lerobot_state(tiny(seed=0)))
    assert report.newly_initialised and all(k.startswith("morphology.") for k in report.newly_initialised)
    assert set(report.newly_initialised) == {k for k in target.state_dict() if k.startswith("morphology.")}


def test_unexpected_key_is_an_error_naming_it():
    state = lerobot_state(tiny())
    state["model.paligemma_with_expert.gemma_expert.model.layers.9.mlp.up_proj.weight"] = torch.zeros(1)
    with pytest.raises(CheckpointError, match=r"unexpected keys.*layers\.9\.mlp\.up_proj"):
        load_pretrained(tiny(), state)
    state = lerobot_state(tiny())
    state["model.state_proj.weight"] = torch.zeros(1)  # a pi0 checkpoint
    with pytest.raises(CheckpointError, match="state_proj"):
        load_pretrained(tiny(), state)


def test_missing_key_is_an_error_naming_it():
    state = lerobot_state(tiny())
    del state["model.time_mlp_out.bias"]
    with pytest.raises(CheckpointError, match=r"missing keys: time_mlp_out\.bias"):
        load_pretrained(tiny(), state)


def test_shape_mismatch_is_an_error_naming_key_and_shapes():
    state = lerobot_state(tiny())
    with pytest.raises(CheckpointError, match=r"vlm\.embed_tokens\.weight has shape \(512, 64\).*expects \(600, 64\)"):
        load_pretrained(Pi05Policy(get_config("tiny", vocab_size=600)), state)


def test_unreadable_or_absent_file_is_an_error(tmp_path):
    (tmp_path / "model.safetensors").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable safetensors"):
        load_pretrained(tiny(), tmp_path / "model.safetensors")
    with pytest.raises(CheckpointError, match=r"no \.safetensors checkpoint"):
        load_pretrained(tiny(), tmp_path / "missing")


def test_a_meta_model_takes_the_checkpoint_tensors_without_copying():
    source = tiny()
    state = lerobot_state(source)
    with torch.device("meta"):
        target = Pi05Policy(get_config("tiny"))
    load_pretrained(target, state)
    assert (
        target.vlm.embed_tokens.weight.data_ptr()
        == state["model.paligemma_with_expert.paligemma.model.language_model.embed_tokens.weight"].data_ptr()
    )
    with torch.device("meta"):
        with_morphology = Pi05Policy(get_config("tiny", "kt"))
    with pytest.raises(CheckpointError, match="meta device"):
        load_pretrained(with_morphology, state)
