"""`image_shift` reaches the training images, and only those."""

import json

from train_helpers import write_config

from morphformer.train.presets import load_config
from morphformer.train.trainer import train


def _first_loss(tmp_path, datasets, shift: int, run: str = "") -> float:
    out = tmp_path / f"shift_{shift}{run}"
    path = write_config(tmp_path / f"c{shift}{run}.yaml", datasets, steps=1, save_interval=1, warmup_steps=0)
    train(load_config(str(path), [f"--output_dir={out}", f"--image_shift={shift}"]), show_progress=False)
    return json.loads((out / "metrics.jsonl").read_text().splitlines()[0])["loss"]


def test_shifted_training_images_change_the_loss_of_the_same_seeded_step(tmp_path, datasets):
    plain = _first_loss(tmp_path, datasets, 0)
    assert _first_loss(tmp_path, datasets, 0, "again") == plain  # the comparison is not noise
    assert _first_loss(tmp_path, datasets, 2) != plain
