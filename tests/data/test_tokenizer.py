import numpy as np
import pytest

from morphformer.data.tokenizer import SentencePieceTokenizer, WordTokenizer, load_tokenizer, make_tokenizer
from morphformer.data.transforms import build_prompt
from morphformer.errors import CheckpointError, ConfigError


def test_word_tokenizer_round_trips_through_its_file(tmp_path):
    tokenizer = WordTokenizer.from_tasks(["put the cube in the bowl", "stack blocks"])
    tokenizer.save(tmp_path)
    loaded = load_tokenizer(tmp_path)
    prompt = build_prompt("stack blocks", np.zeros(3))
    assert loaded.encode(prompt) == tokenizer.encode(prompt)
    assert loaded.vocab_size == tokenizer.vocab_size < 300


def test_sentencepiece_tokenizer_has_the_same_interface(sentencepiece_model, tmp_path):
    tokenizer = make_tokenizer(str(sentencepiece_model), tasks=[])
    assert isinstance(tokenizer, SentencePieceTokenizer)
    ids = tokenizer.encode("Task: put the cube in the bowl, State: 3 4;\nAction: ")
    assert ids[0] == 2 and tokenizer.pad_id == 0 and tokenizer.vocab_size == 96  # conftest's vocab_size
    tokenizer.save(tmp_path)
    assert load_tokenizer(tmp_path).encode("the cube") == tokenizer.encode("the cube")


def test_missing_sentencepiece_model_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match=r"tokenizer\.model"):
        SentencePieceTokenizer.from_name(str(tmp_path / "nowhere" / "model"))


def test_missing_tokenizer_file_is_a_checkpoint_error(tmp_path):
    with pytest.raises(CheckpointError, match=r"tokenizer\.json"):
        load_tokenizer(tmp_path)
