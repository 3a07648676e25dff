"""`random_shift`, the training images' augmentation."""

import pytest
import torch

from morphformer.data.transforms import random_shift
from morphformer.errors import ConfigError
from morphformer.train.config import TrainConfig


def test_random_shift_crops_each_image_from_its_replicate_padded_self_at_its_own_offset():
    images = torch.arange(2 * 3 * 8 * 8, dtype=torch.float32).reshape(2, 3, 8, 8)
    shifted = random_shift(images, 2, torch.Generator().manual_seed(0))
    assert shifted.shape == images.shape
    padded = torch.nn.functional.pad(images, (2, 2, 2, 2), mode="replicate")
    offsets = [
        next((y, x) for y in range(5) for x in range(5) if torch.equal(padded[i, :, y : y + 8, x : x + 8], shifted[i]))
        for i in range(2)
    ]
    draws = {
        tuple(map(tuple, random_shift(images, 2, torch.Generator().manual_seed(s)).flatten(1).tolist()))
        for s in range(8)
    }
    assert len(offsets) == 2 and len(draws) > 1  # found, and not always the same crop


def test_image_shift_is_a_non_negative_integer():
    assert TrainConfig().image_shift == 0
    with pytest.raises(ConfigError, match="image_shift"):
        TrainConfig(image_shift=-1)
