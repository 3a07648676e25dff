"""Multi-embodiment mixtures: every mini-batch holds ONE embodiment, drawn by the configured ratios.

Sampling is a pure function of (seed, step, rank): step k's embodiment is drawn from the ratios
with `rng(seed, k)` (shared by all processes, so a global batch is one embodiment), and its frames
with `rng(seed, k, rank)`: uniformly over the embodiment's frames, datasets weighted by their
`weight`, with replacement. Resuming at step k therefore needs no sampler state, and a resumed
run sees exactly the batches of an uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import torch
from torch.utils.data import DataLoader

from morphformer.data.dataset import EmbodimentDataset
from morphformer.data.transforms import PolicyBatch, PolicyTransform, collate
from morphformer.embodiment.core import EmbodimentBatch

SampleKey = tuple[int, int]  # (dataset index, frame index)


@dataclass(frozen=True)
class MixtureSampler:
    """groups: dataset indices per embodiment; group_weights: the embodiment ratios (e.g. 8:2)."""

    groups: tuple[tuple[int, ...], ...]
    group_weights: tuple[float, ...]
    dataset_weights: tuple[float, ...]
    dataset_sizes: tuple[int, ...]
    batch_size: int  # per process
    seed: int
    rank: int = 0

    def group_of_step(self, step: int) -> int:
        p = np.asarray(self.group_weights, np.float64)
        return int(np.random.default_rng([self.seed, step]).choice(len(p), p=p / p.sum()))

    def batch(self, step: int) -> list[SampleKey]:
        members = self.groups[self.group_of_step(step)]
        rng = np.random.default_rng([self.seed, step, self.rank, 1])
        p = np.asarray([self.dataset_weights[d] for d in members], np.float64)
        picks = rng.choice(len(members), size=self.batch_size, p=p / p.sum())
        return [(members[i], int(rng.integers(self.dataset_sizes[members[i]]))) for i in picks]


class StepBatches(torch.utils.data.Sampler):
    """The batch sampler of steps [start, stop): yields step k's list of sample keys."""

    def __init__(self, sampler: MixtureSampler, start: int, stop: int):
        self.sampler, self.start, self.stop = sampler, start, stop

    def __iter__(self) -> Iterator[list[SampleKey]]:
        return (self.sampler.batch(step) for step in range(self.start, self.stop))

    def __len__(self) -> int:
        return self.stop - self.start


class MixtureDataset(torch.utils.data.Dataset):
    """`(dataset index, frame index)` -> transformed sample; collates a batch of one embodiment."""

    def __init__(self, datasets: list[EmbodimentDataset], transform: PolicyTransform):
        self.datasets, self.transform = datasets, transform
        self.emb_batches = {d.embodiment.name: EmbodimentBatch.from_embodiments([d.embodiment]) for d in datasets}

    def __getitem__(self, key: SampleKey) -> dict:
        dataset_index, frame = key
        dataset = self.datasets[dataset_index]
        item = self.transform(dataset[frame], dataset.embodiment.name)
        item["embodiment"] = dataset.embodiment.name
        item["sample_id"] = f"{dataset.spec.label}[{frame}]"
        return item

    def collate(self, items: list[dict]) -> PolicyBatch:
        names = {it["embodiment"] for it in items}
        if len(names) != 1:
            raise ValueError(f"a mini-batch must hold one embodiment, got {sorted(names)}")
        return collate(items, self.emb_batches[names.pop()], tuple(it["sample_id"] for it in items))


def make_sampler(datasets: list[EmbodimentDataset], batch_size: int, seed: int, rank: int = 0) -> MixtureSampler:
    """Group datasets by embodiment; an embodiment's ratio is the sum of its datasets' weights."""
    order: dict[str, list[int]] = {}
    for i, d in enumerate(datasets):
        order.setdefault(d.embodiment.name, []).append(i)
    weights = tuple(float(d.spec.weight) for d in datasets)
    return MixtureSampler(
        groups=tuple(tuple(v) for v in order.values()),
        group_weights=tuple(sum(weights[i] for i in v) for v in order.values()),
        dataset_weights=weights,
        dataset_sizes=tuple(len(d) for d in datasets),
        batch_size=batch_size,
        seed=seed,
        rank=rank,
    )


def make_loader(
    dataset: MixtureDataset, sampler: MixtureSampler, start: int, stop: int, num_workers: int = 0
) -> DataLoader:
    """Batches of steps [start, stop). A private generator keeps the loader from touching the global RNG."""
    return DataLoader(
        dataset,
        batch_sampler=StepBatches(sampler, start, stop),
        collate_fn=dataset.collate,
        num_workers=num_workers,
        generator=torch.Generator().manual_seed(sampler.seed),
        prefetch_factor=4 if num_workers else None,
    )
