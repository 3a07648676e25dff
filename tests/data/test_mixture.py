import numpy as np
import pytest

from morphformer.data.dataset import DatasetSpec, EmbodimentDataset
from morphformer.data.mixture import MixtureDataset, MixtureSampler, make_loader, make_sampler
from morphformer.data.normalize import EmbodimentStats
from morphformer.data.tokenizer import WordTokenizer
from morphformer.data.transforms import PolicyTransform


def _sampler(**changes):
    base = dict(
        groups=((0,), (1, 2)),
        group_weights=(8.0, 2.0),
        dataset_weights=(8.0, 1.0, 1.0),
        dataset_sizes=(100, 50, 50),
        batch_size=4,
        seed=0,
    )
    return MixtureSampler(**{**base, **changes})


def test_embodiments_are_drawn_by_their_ratio():
    sampler = _sampler()
    share = np.mean([sampler.group_of_step(step) == 0 for step in range(4000)])
    assert abs(share - 0.8) < 0.02


def test_each_batch_holds_one_embodiment():
    sampler = _sampler()
    for step in range(200):
        datasets = {d for d, _ in sampler.batch(step)}
        assert datasets <= {0} or datasets <= {1, 2}


def test_batches_are_a_function_of_seed_step_and_rank():
    a, b = _sampler(), _sampler()
    assert [a.batch(s) for s in range(20)] == [b.batch(s) for s in range(20)]
    assert a.batch(5) != _sampler(seed=1).batch(5)
    other_rank = _sampler(rank=1)
    assert all(a.group_of_step(s) == other_rank.group_of_step(s) for s in range(50))  # one embodiment per global batch
    assert a.batch(5) != other_rank.batch(5)


@pytest.fixture
def mixture(panda_dataset, so101_dataset, panda, so101):
    datasets = [
        EmbodimentDataset(DatasetSpec("local/panda", "panda", root=str(panda_dataset), weight=8), panda, horizon=4),
        EmbodimentDataset(DatasetSpec("local/so101", "so101", root=str(so101_dataset), weight=2), so101, horizon=4),
    ]
    stats = {d.embodiment.name: EmbodimentStats.from_arrays(d.statistics_arrays()) for d in datasets}
    transform = PolicyTransform(WordTokenizer.from_tasks(["pick up the red cube"]), stats, 16, ("scene", "wrist"), 32)
    return MixtureDataset(datasets, transform), make_sampler(datasets, batch_size=3, seed=0)


def test_loader_batches_have_one_embodiment_and_its_real_dims(mixture):
    dataset, sampler = mixture
    dims = {"panda": 8, "so101": 6}
    for batch in make_loader(dataset, sampler, 0, 8, num_workers=1):
        (name,) = set(batch.emb.names)
        assert batch.action_dim_mask.sum(1).tolist() == [dims[name]] * 3
        assert batch.actions.shape == (3, 4, 32) and not batch.actions[:, :, dims[name] :].any()


def test_loader_started_at_step_k_gives_the_batches_of_step_k(mixture):
    dataset, sampler = mixture
    full = list(make_loader(dataset, sampler, 0, 6))
    tail = list(make_loader(dataset, sampler, 4, 6))
    assert [b.sample_ids for b in full[4:]] == [b.sample_ids for b in tail]
    assert all((a.actions == b.actions).all() for a, b in zip(full[4:], tail, strict=True))
