"""`morphformer check`: a config's bindings against its datasets' meta/ files, nothing written;
`train` runs the same check before its run folder exists (issue 32's fix 4: a config file whose
`datasets:` replaces a state-track preset's lost `env_state_key`, and the run failed at its first
batch leaving config.yaml and tensorboard/ behind)."""

import pytest
import yaml

from morphformer.cli import main
from morphformer.embodiment import load_embodiment
from morphformer.testing.random_dataset import write_random_dataset


@pytest.fixture(scope="module")
def panda_data(tmp_path_factory):
    """A state-track-like Panda dataset: state, action and a 14-dim environment state, no cameras."""
    root = tmp_path_factory.mktemp("check") / "panda"
    joints = load_embodiment("panda").joint_names
    return write_random_dataset(root, joints, episodes=1, frames=6, cameras=(), env_state_dims=14, tasks=("put it in",))


def _config(tmp_path, data, **dataset):
    path = tmp_path / "config.yaml"
    spec = {"repo_id": "local/panda", "embodiment": "panda", "root": str(data), **dataset}
    path.write_text(yaml.safe_dump({"preset": "sim_panda", "datasets": [spec], "output_dir": str(tmp_path / "run")}))
    return path


def _one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    return err


def test_check_prints_the_resolved_bindings_and_writes_nothing(panda_data, tmp_path, capsys):
    config = _config(tmp_path, panda_data, env_state_key="observation.environment_state", action_space="delta")
    assert main(["check", "--config", str(config), "--steps=5"]) == 0
    out = capsys.readouterr().out
    assert "env_state_dim 14" in out and "tokenizer word" in out
    assert (
        "robot panda (panda): 8 action joints panda_joint1," in out
        and "action space delta (panda_finger_joint1 absolute)" in out
    )
    assert "env state observation.environment_state [14]" in out and "1 episodes, 6 frames" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.yaml"]


def test_a_replaced_datasets_list_without_env_state_key_is_refused_by_check_and_train_before_any_write(
    panda_data, tmp_path, capsys
):
    config = _config(tmp_path, panda_data)  # the preset's datasets had env_state_key; this list has none
    assert main(["check", "--config", str(config)]) == 2
    err = _one_error_line(capsys)
    assert "datasets[0]" in err and "env_state_key" in err and "model.env_state_dim" in err
    assert main(["train", "--config", str(config), "--steps=1", "--no-progress"]) == 2
    assert "env_state_key" in _one_error_line(capsys)
    assert not (tmp_path / "run").exists()  # no config.yaml, no tensorboard/


@pytest.mark.parametrize(
    ("dataset", "overrides", "message"),
    [
        ({"embodiment": "so101"}, [], "has 8 dims but embodiment 'so101' has 6 action joints"),
        ({}, ["--model.env_state_dim=4"], "has 14 dims, more than model.env_state_dim=4"),
        ({}, ["--model.max_token_len=8"], "tokens, more than max_token_len=8"),
        ({"env_state_key": "observation.objects"}, [], "no feature 'observation.objects'"),
        ({"action_joints": ["panda_joint2", "panda_joint1"]}, [], "has 8 dims but embodiment 'panda' has 2"),
    ],
)
def test_a_bad_binding_is_one_line_and_exit_2(panda_data, tmp_path, capsys, dataset, overrides, message):
    config = _config(tmp_path, panda_data, **{"env_state_key": "observation.environment_state", **dataset})
    assert main(["check", "--config", str(config), *overrides]) == 2
    assert message in _one_error_line(capsys)
