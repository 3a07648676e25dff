"""Localisation co-training (`model.localization_dim`): the trainer logs its parts, and a dataset
without an environment state is refused before training starts."""

import json

import pytest
from train_helpers import TASK, write_config

from morphformer.embodiment import load_embodiment
from morphformer.errors import ConfigError
from morphformer.testing.random_dataset import write_random_dataset
from morphformer.train.presets import load_config
from morphformer.train.trainer import train


@pytest.fixture(scope="module")
def env_datasets(tmp_path_factory):
    root = tmp_path_factory.mktemp("env_data")
    return {
        name: write_random_dataset(
            root / name,
            load_embodiment(name).joint_names,
            episodes=2,
            frames=12,
            tasks=(TASK,),
            seed=i,
            env_state_dims=14,
        )
        for i, name in enumerate(("panda", "so101"))
    }


def _config(tmp_path, datasets, bind_env_state=True, extra=()):
    path = write_config(tmp_path / "c.yaml", datasets, steps=2, save_interval=2, warmup_steps=0)
    overrides = [f"--output_dir={tmp_path / 'run'}", "--model.localization_dim=14", "--model.localization_weight=0.5"]
    overrides += list(extra)
    if bind_env_state:
        overrides += [f"--datasets.{i}.env_state_key=observation.environment_state" for i in range(len(datasets))]
    return load_config(str(path), overrides)


def test_the_trainer_logs_the_flow_and_localization_losses_that_make_up_the_loss(tmp_path, env_datasets):
    train(_config(tmp_path, env_datasets), show_progress=False)
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert len(rows) == 2
    for row in rows:
        assert row["localization_loss"] > 0
        assert row["loss"] == pytest.approx(row["flow_loss"] + 0.5 * row["localization_loss"], rel=1e-5)


def test_localization_without_an_environment_state_is_refused_before_training(tmp_path, env_datasets):
    with pytest.raises(ConfigError, match="env_state_key"):
        train(_config(tmp_path, env_datasets, bind_env_state=False), show_progress=False)
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_localization_dim_weights_come_from_an_override_and_survive_the_saved_config(tmp_path, env_datasets):
    from morphformer.train.config import TrainConfig

    weights = "[1, 1, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0]"
    config = load_config(
        str(write_config(tmp_path / "c.yaml", env_datasets, steps=2)),
        ["--model.localization_dim=14", f"--model.localization_dim_weights={weights}"],
    )
    assert config.model.localization_dim_weights == (1, 1, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0)
    assert TrainConfig.from_dict(config.to_dict()).model == config.model
    with pytest.raises(ConfigError, match="localization_dim is 14"):
        load_config(
            str(tmp_path / "c.yaml"), ["--model.localization_dim=14", "--model.localization_dim_weights=[1, 1]"]
        )


def test_a_policy_trained_with_the_localization_token_loads_with_it(tmp_path, env_datasets):
    from morphformer.policy import load_policy

    train(_config(tmp_path, env_datasets, extra=["--model.localization_token=true"]), show_progress=False)
    policy = load_policy(tmp_path / "run", embodiment="panda")
    assert policy.model.config.localization_token
    assert policy.model.localization_proj is not None
