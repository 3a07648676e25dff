"""Tiny trained checkpoints for tests and benchmarks: a step or two of training on random data."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from morphformer.data.dataset import DatasetSpec
    from morphformer.model.configuration import Pi05Config
    from morphformer.train.config import TrainConfig


def smoke_config(output_dir: Path, datasets: tuple[DatasetSpec, ...], steps: int = 1, **fields) -> TrainConfig:
    """`steps` steps at batch 2 with one checkpoint at the end: no warm-up, no loader workers.

    `fields` sets any other `TrainConfig` field (`model`, `tokenizer`, `image_slots`, ...).
    """
    from morphformer.train.config import TrainConfig

    defaults = dict(batch_size=2, warmup_steps=0, save_interval=steps, log_interval=1, num_workers=0)
    return TrainConfig(steps=steps, output_dir=str(output_dir), datasets=tuple(datasets), **{**defaults, **fields})


def random_checkpoint(
    root: Path,
    embodiments: tuple[str, ...] = ("panda",),
    tasks: tuple[str, ...] = ("pick up the red cube",),
    model: Pi05Config | None = None,
    episodes: int = 2,
    frames: int = 8,
    steps: int = 1,
    **fields,
) -> Path:
    """Writes a random dataset per built-in embodiment under `root`/data and trains on all of them.

    Images are written at the model's input size. Returns the final checkpoint folder
    (`root`/run/checkpoints/step_<steps>); `fields` go to `smoke_config`.
    """
    from morphformer.data.dataset import DatasetSpec
    from morphformer.embodiment import load_embodiment
    from morphformer.model.configuration import get_config
    from morphformer.testing.random_dataset import write_random_dataset
    from morphformer.train.trainer import train

    model = model or get_config("tiny", "kt_mix_film")
    root = Path(root)
    datasets = []
    for name in embodiments:
        data = root / "data" / name
        joints = load_embodiment(name).joint_names
        write_random_dataset(
            data, joints, episodes=episodes, frames=frames, image_size=model.vision.image_size, tasks=tasks
        )
        datasets.append(DatasetSpec(f"local/{name}", name, root=str(data)))
    return train(smoke_config(root / "run", tuple(datasets), steps, model=model, **fields), show_progress=False)
