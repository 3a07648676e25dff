"""The PaliGemma SentencePiece tokenizer path, offline: a hub id from the local cache, and a
training run whose checkpoint carries the tokenizer. The SentencePiece model is trained in the
test (the `sentencepiece` package) with PaliGemma's special ids, so the real code path runs."""

from __future__ import annotations

import numpy as np
import pytest
import sentencepiece

from morphformer.data.tokenizer import SENTENCEPIECE_FILE, SentencePieceTokenizer, load_tokenizer
from morphformer.errors import ConfigError

PALIGEMMA = "google/paligemma-3b-pt-224"
TASK = "put the cube in the bowl"


def test_hub_id_resolves_offline_from_the_local_cache(sentencepiece_model, tmp_path, monkeypatch):
    import huggingface_hub.constants

    revision = "1" * 40
    repo = tmp_path / f"models--{PALIGEMMA.replace('/', '--')}"
    (repo / "refs").mkdir(parents=True)
    (repo / "refs" / "main").write_text(revision)
    (repo / "snapshots" / revision).mkdir(parents=True)
    (repo / "snapshots" / revision / SENTENCEPIECE_FILE).symlink_to(sentencepiece_model)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(tmp_path))
    tokenizer = SentencePieceTokenizer.from_name(PALIGEMMA)
    reference = sentencepiece.SentencePieceProcessor(model_file=str(sentencepiece_model))
    assert tokenizer.encode(f"Task: {TASK}, State: 3 4;\nAction: ") == [2] + reference.encode(
        f"Task: {TASK}, State: 3 4;\nAction: "
    )
    with pytest.raises(ConfigError, match="hub download failed"):
        SentencePieceTokenizer.from_name("google/not-cached")


def test_training_run_with_the_sentencepiece_tokenizer_serves_its_prompts(sentencepiece_model, tmp_path):
    from morphformer.embodiment import load_embodiment
    from morphformer.model.configuration import get_config
    from morphformer.policy import load_policy
    from morphformer.testing.checkpoints import random_checkpoint

    joints = load_embodiment("so101").joint_names
    checkpoint = random_checkpoint(
        tmp_path,
        ("so101",),
        tasks=(TASK,),
        model=get_config("tiny", max_token_len=128),
        episodes=1,
        tokenizer=str(sentencepiece_model),
    )
    assert (checkpoint / SENTENCEPIECE_FILE).read_bytes() == sentencepiece_model.read_bytes()
    saved = load_tokenizer(checkpoint)
    assert isinstance(saved, SentencePieceTokenizer) and saved.vocab_size == 96
    policy = load_policy(checkpoint)
    image = np.zeros((32, 32, 3), np.uint8)
    actions = policy.infer(
        {"state": np.zeros(len(joints), np.float32), "images": {"scene": image, "wrist": image}, "task": TASK}
    )
    assert actions.shape == (16, len(joints)) and np.isfinite(actions).all()
