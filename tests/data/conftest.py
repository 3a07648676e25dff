"""Small LeRobot datasets written with LeRobot's own writer (random data, 16x16 images), and a
small SentencePiece model trained on pi0.5 prompts (the PaliGemma tokenizer's code path, offline)."""

import pytest

from morphformer.embodiment import load_embodiment
from morphformer.testing.random_dataset import write_random_dataset
from morphformer.testing.sentencepiece_model import write_sentencepiece_model


@pytest.fixture(scope="session")
def so101():
    return load_embodiment("so101")


@pytest.fixture(scope="session")
def panda():
    return load_embodiment("panda")


@pytest.fixture(scope="session")
def so101_dataset(tmp_path_factory, so101):
    return write_random_dataset(tmp_path_factory.mktemp("data") / "so101", so101.joint_names, episodes=2, frames=10)


@pytest.fixture(scope="session")
def panda_dataset(tmp_path_factory, panda):
    return write_random_dataset(
        tmp_path_factory.mktemp("data") / "panda", panda.joint_names, episodes=2, frames=10, seed=1
    )


@pytest.fixture(scope="session")
def sentencepiece_model(tmp_path_factory):
    """A SentencePiece model file with PaliGemma's special ids (pad 0, eos 1, bos 2, unk 3)."""
    return write_sentencepiece_model(tmp_path_factory.mktemp("paligemma_spm"), "put the cube in the bowl")
