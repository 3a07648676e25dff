"""`load_policy`: raw observations in, action chunks [H, J] in robot units out."""

import numpy as np
import pytest
import torch
from train_helpers import TASK, write_config

from morphformer.errors import ConfigError
from morphformer.policy import load_policy
from morphformer.train.presets import load_config
from morphformer.train.trainer import train


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory, datasets):
    root = tmp_path_factory.mktemp("policy")
    config = load_config(
        str(write_config(root / "c.yaml", datasets, steps=2, save_interval=2, warmup_steps=1, ema_decay=0.9))
    )
    return train(config.replace(output_dir=str(root / "run")), show_progress=False)


def _obs(num_joints):
    rng = np.random.default_rng(0)
    images = {
        "scene": rng.integers(0, 256, (48, 64, 3), dtype=np.uint8),
        "wrist": rng.integers(0, 256, (32, 32, 3), dtype=np.uint8),
    }
    return {"state": rng.normal(size=num_joints).astype(np.float32), "images": images, "task": TASK}


def test_infer_gives_a_chunk_in_robot_units(checkpoint):
    policy = load_policy(checkpoint, embodiment="so101")
    actions = policy.infer(_obs(6))
    assert actions.shape == (16, 6) and actions.dtype == np.float32 and np.isfinite(actions).all()
    assert policy.infer_batch([_obs(6)] * 3).shape == (3, 16, 6)


def test_infer_unnormalises_the_sampled_actions(checkpoint):
    policy = load_policy(checkpoint.parent.parent, embodiment="panda")  # a run folder means its latest step
    noise = torch.randn(1, 16, 32)
    got = policy.infer_batch([_obs(8)], noise=noise)[0]
    from morphformer.data.transforms import collate
    from morphformer.embodiment import EmbodimentBatch

    emb = policy.embodiments["panda"]
    batch = collate([policy.transform(_obs(8), "panda")], EmbodimentBatch.from_embodiments([emb]))
    raw = policy.model.sample_actions(batch.obs, batch.emb, noise=noise)[0, :, :8].numpy()
    np.testing.assert_allclose(got, policy.transform.norm_stats["panda"].action.unnormalize(raw), rtol=1e-5, atol=1e-5)


def test_mixture_checkpoint_needs_the_embodiment_named(checkpoint):
    policy = load_policy(checkpoint)
    with pytest.raises(ConfigError, match="pass embodiment="):
        policy.infer(_obs(6))
    assert policy.infer(_obs(6), embodiment="so101").shape == (16, 6)
    with pytest.raises(ConfigError, match="ur5e"):
        load_policy(checkpoint, embodiment="ur5e")


def test_ema_weights_are_saved_and_used(checkpoint):
    assert (checkpoint / "ema.safetensors").is_file()
    with_ema, without = (
        load_policy(checkpoint, embodiment="so101"),
        load_policy(checkpoint, embodiment="so101", use_ema=False),
    )
    name = "action_out_proj.weight"
    assert not torch.equal(with_ema.model.state_dict()[name], without.model.state_dict()[name])


def test_eval_hook_runs_on_the_saved_checkpoints(tmp_path, datasets):
    calls = []
    config = load_config(
        str(write_config(tmp_path / "c.yaml", datasets, steps=4, save_interval=4, warmup_steps=0, eval_interval=2))
    )
    train(
        config.replace(output_dir=str(tmp_path / "run")),
        on_eval=lambda step, path: calls.append((step, path.name, path.is_dir())),
        show_progress=False,
    )
    assert calls == [(2, "step_00000002", True), (4, "step_00000004", True)]
