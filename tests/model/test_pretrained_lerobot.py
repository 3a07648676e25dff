"""pi0.5 weights saved by LeRobot's own `PI05Policy.save_pretrained` load into our model.

LeRobot hard-codes the 257,152-token vocabulary and a 2048-wide projector, so its smallest
PI05Policy is ~600M parameters. The test runs LeRobot's code unchanged on the parity preset's
sizes (`lerobot_parity`, as `test_parity_lerobot.py` does) with a 512-token vocabulary, which
keeps the saved checkpoint at ~260 MB.
"""

from __future__ import annotations

import pytest
import torch
from safetensors.torch import load_file

pytest.importorskip("lerobot.policies.pi05.modeling_pi05")

from lerobot.policies.pi05 import modeling_pi05
from torch import nn

from morphformer.errors import ConfigError
from morphformer.model import Pi05Policy, get_config
from morphformer.model.convert import lerobot_key, load_pretrained
from morphformer.testing.lerobot_peer import lerobot_config, lerobot_sizes
from morphformer.train.trainer import resolve_weights

VOCAB = 512
CONFIG = get_config("lerobot_parity", "kt_mix_film", vocab_size=VOCAB)
HUB_ID = "local-test/pi05_small"


@pytest.fixture(scope="module")
def lerobot_checkpoint(tmp_path_factory):
    """(LeRobot's saved folder, its state dict) for a seeded random PI05Policy.

    The core `PI05Pytorch` is built on the meta device (LeRobot's own constructor), its three
    vocabulary-sized modules swapped for VOCAB-sized ones, then materialised and seeded; the
    `PI05Policy` wrapper and `save_pretrained` are LeRobot's, unchanged."""
    config = lerobot_config(CONFIG)
    with pytest.MonkeyPatch.context() as patch, lerobot_sizes(CONFIG):
        with torch.device("meta"):
            model = modeling_pi05.PI05Pytorch(config)
            paligemma = model.paligemma_with_expert.paligemma
            paligemma.model.language_model.embed_tokens = nn.Embedding(VOCAB, CONFIG.vlm.width)
            paligemma.lm_head = nn.Linear(CONFIG.vlm.width, VOCAB, bias=False)
            model.paligemma_with_expert.gemma_expert.lm_head = nn.Linear(CONFIG.expert.width, VOCAB, bias=False)
        model.to_empty(device="cpu")
        generator = torch.Generator().manual_seed(0)
        with torch.no_grad():
            for param in model.parameters():
                param.normal_(0.0, 0.02, generator=generator)
        patch.setattr(modeling_pi05, "PI05Pytorch", lambda *args, **kwargs: model)  # PI05Policy wraps this one
        policy = modeling_pi05.PI05Policy(config)
    folder = tmp_path_factory.mktemp("lerobot") / "pi05_small"
    policy.save_pretrained(folder)
    return folder, {k: v.detach().clone() for k, v in policy.state_dict().items()}


def ours(seed: int = 1) -> Pi05Policy:
    torch.manual_seed(seed)
    return Pi05Policy(CONFIG)


def test_lerobot_save_pretrained_folder_loads_every_pi05_weight(lerobot_checkpoint):
    folder, theirs = lerobot_checkpoint
    assert (folder / "config.json").is_file() and (folder / "model.safetensors").is_file()
    model = ours()
    report = load_pretrained(model, resolve_weights(str(folder)))
    state = model.state_dict()
    for key in report.loaded:
        torch.testing.assert_close(state[key], theirs[lerobot_key(key)], rtol=0, atol=0, msg=key)
    assert {k for k in state if not k.startswith("morphology.")} == set(report.loaded)


def test_load_report_lists_exactly_the_morphology_parameters_as_new(lerobot_checkpoint):
    folder, _ = lerobot_checkpoint
    model, fresh = ours(seed=1), ours(seed=1)
    report = load_pretrained(model, resolve_weights(str(folder)))
    morphology = sorted(k for k in model.state_dict() if k.startswith("morphology."))
    assert morphology and sorted(report.newly_initialised) == morphology
    fresh_state = fresh.state_dict()
    for key in morphology:  # untouched by the load: still their (zero-final-layer) initialisation
        torch.testing.assert_close(model.state_dict()[key], fresh_state[key], rtol=0, atol=0, msg=key)


def _offline_hub_snapshot(cache, repo_id: str, files: dict) -> None:
    """The hub cache layout huggingface_hub resolves offline: refs/main -> snapshots/<rev>/<files>."""
    revision = "0" * 40
    repo = cache / f"models--{repo_id.replace('/', '--')}"
    (repo / "refs").mkdir(parents=True)
    (repo / "refs" / "main").write_text(revision)
    snapshot = repo / "snapshots" / revision
    snapshot.mkdir(parents=True)
    for name, source in files.items():
        (snapshot / name).symlink_to(source)


def test_hub_id_resolves_offline_from_the_local_cache(lerobot_checkpoint, tmp_path, monkeypatch):
    import huggingface_hub.constants

    folder, _ = lerobot_checkpoint
    _offline_hub_snapshot(tmp_path, HUB_ID, {n: folder / n for n in ("config.json", "model.safetensors")})
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(tmp_path))
    resolved = resolve_weights(HUB_ID)
    assert set(load_file(resolved / "model.safetensors")) == set(load_file(folder / "model.safetensors"))
    report = load_pretrained(ours(), resolved)
    assert report.newly_initialised and all(k.startswith("morphology.") for k in report.newly_initialised)
    with pytest.raises(ConfigError, match="not a local path and the hub download failed"):
        resolve_weights("local-test/not_cached")
