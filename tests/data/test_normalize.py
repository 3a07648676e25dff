import numpy as np
import pytest

from morphformer.data.normalize import EmbodimentStats, QuantileStats, load_norm_stats, save_norm_stats
from morphformer.errors import CheckpointError


def test_quantiles_map_to_minus_one_and_one():
    values = np.random.default_rng(0).normal(size=(5000, 3)) * [1.0, 10.0, 0.1] + [0.0, 5.0, -2.0]
    stats = QuantileStats.from_data(values)
    np.testing.assert_allclose(stats.normalize(stats.q01), -1.0, atol=1e-6)
    np.testing.assert_allclose(stats.normalize(stats.q99), 1.0, atol=1e-6)
    inside = stats.normalize(values)
    assert 0.97 < np.mean((inside >= -1) & (inside <= 1)) < 0.99


def test_round_trip_is_the_identity():
    values = np.random.default_rng(1).uniform(-3, 3, size=(200, 6))
    stats = QuantileStats.from_data(values)
    np.testing.assert_allclose(stats.unnormalize(stats.normalize(values)), values, atol=1e-5)


def test_constant_dim_is_centred_not_blown_up():
    values = np.random.default_rng(2).normal(size=(100, 2))
    values[:, 1] = 0.04  # e.g. a gripper that never moves in the data
    stats = QuantileStats.from_data(values)
    out = stats.normalize(values + [0.0, 0.5])
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out[:, 1], 0.5, atol=1e-6)  # unit scale: offsets survive unchanged
    np.testing.assert_allclose(stats.unnormalize(stats.normalize(values))[:, 1], 0.04, atol=1e-6)


def test_large_datasets_are_subsampled_with_a_seed():
    values = np.random.default_rng(3).normal(size=(3000, 2))
    a, b = (QuantileStats.from_data(values, max_samples=500, seed=7) for _ in range(2))
    np.testing.assert_array_equal(a.q01, b.q01)
    np.testing.assert_allclose(a.q99, QuantileStats.from_data(values).q99, atol=0.3)


def test_stats_round_trip_through_json(tmp_path):
    rng = np.random.default_rng(4)
    with_env = EmbodimentStats.from_arrays(
        {key: rng.normal(size=(50, dims)) for key, dims in (("state", 6), ("action", 6), ("env_state", 14))}
    )
    without_env = EmbodimentStats.from_arrays({"state": rng.normal(size=(50, 8)), "action": rng.normal(size=(40, 8))})
    stats = {"so101": with_env, "panda": without_env}
    save_norm_stats(stats, tmp_path)
    loaded = load_norm_stats(tmp_path)
    assert loaded.keys() == stats.keys()
    for name, saved in stats.items():
        for key in ("state", "action", "env_state"):
            want, got = getattr(saved, key), getattr(loaded[name], key)
            assert (got is None) == (want is None), f"{name} {key}"
            if want is not None:
                np.testing.assert_array_equal(
                    np.stack([got.q01, got.q99]), np.stack([want.q01, want.q99]), err_msg=f"{name} {key}"
                )


def test_corrupt_stats_file_is_a_checkpoint_error(tmp_path):
    (tmp_path / "norm_stats.json").write_text("{not json")
    with pytest.raises(CheckpointError, match=r"norm_stats\.json"):
        load_norm_stats(tmp_path)
