"""The LeRobot plugin: `lerobot-train --policy.type=morph_pi05` trains 20 steps offline on a
local dataset, and the checkpoint reloads through LeRobot's own factory."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")  # before lerobot is imported (outside tests/, no conftest)
os.environ.setdefault("HF_DATASETS_OFFLINE", "1")

import pytest
import torch
from safetensors.torch import load_file

from morphformer.embodiment import load_embodiment
from morphformer.model.configuration import MorphologyConfig
from morphformer.testing.random_dataset import write_random_dataset

pytest.importorskip("lerobot_policy_morphformer", reason="pip install -e plugins/lerobot_policy_morphformer")

from lerobot_policy_morphformer import MorphPi05Config

TASK = "put the cube in the bowl"


def test_every_morphology_option_is_a_policy_flag():
    flags = {f.name: f.default for f in dataclasses.fields(MorphPi05Config)}
    for option in dataclasses.fields(MorphologyConfig):
        assert option.name in flags, f"--policy.{option.name} is missing"
        assert flags[option.name] == option.default, option.name


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("plugin")
    data = write_random_dataset(
        root / "data", load_embodiment("panda").joint_names, episodes=2, frames=12, image_size=32, tasks=(TASK,)
    )
    argv = [
        str(Path(sys.executable).with_name("lerobot-train")),
        "--policy.type=morph_pi05",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--policy.embodiment=panda",
        "--policy.kinematic_tokens=true",
        "--policy.topology=mix",
        "--policy.film=true",
        "--policy.chunks=2",
        f"--dataset.repo_id=local/{data.name}",
        f"--dataset.root={data}",
        "--dataset.video_backend=pyav",
        "--steps=20",
        "--batch_size=2",
        "--num_workers=0",
        "--save_freq=20",
        "--log_freq=10",
        "--wandb.enable=false",
        f"--output_dir={root / 'out'}",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=600, cwd=root)
    assert done.returncode == 0, done.stderr[-3000:]
    return data, root / "out" / "checkpoints" / "last" / "pretrained_model"


def test_lerobot_train_checkpoint_reloads_with_its_morphology(trained):
    from lerobot.policies.factory import get_policy_class

    _, checkpoint = trained
    policy = get_policy_class("morph_pi05").from_pretrained(checkpoint)
    config = policy.config
    assert (config.kinematic_tokens, config.topology, config.film, config.chunks) == (True, "mix", True, 2)
    assert policy.model.config.morphology == MorphologyConfig(**config.morphology_fields())
    assert TASK.split()[-1] in config.prompt_words
    saved = load_file(checkpoint / "model.safetensors")
    state = policy.state_dict()
    assert any(k.startswith("model.morphology.") for k in saved)
    for key, value in saved.items():
        torch.testing.assert_close(state[key], value, rtol=0, atol=0, msg=key)


def test_reloaded_policy_acts_through_lerobot_processors(trained):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    data, checkpoint = trained
    policy = get_policy_class("morph_pi05").from_pretrained(checkpoint).eval()
    preprocess, postprocess = make_pre_post_processors(policy.config, pretrained_path=str(checkpoint))
    frame = LeRobotDataset(f"local/{data.name}", root=data, video_backend="pyav")[0]
    action = postprocess(policy.select_action(preprocess(frame)))
    assert action.shape == (1, 8) and torch.isfinite(action).all()
    assert len(policy._queue) == policy.config.n_action_steps - 1  # the rest of the chunk is queued


def _so101_config(**fields) -> MorphPi05Config:
    from lerobot.configs.types import FeatureType, PolicyFeature

    config = MorphPi05Config(**{"embodiment": "so101", "device": "cpu", "push_to_hub": False, **fields})
    config.input_features = {
        "observation.state": PolicyFeature(FeatureType.STATE, (6,)),
        "observation.images.front": PolicyFeature(FeatureType.VISUAL, (3, 32, 32)),
    }
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (6,))}
    return config


def test_apft_trains_only_the_action_policy_and_pretrained_pi05_weights_load(tmp_path):
    from lerobot_policy_morphformer.modeling_morph_pi05 import MorphPi05Policy
    from safetensors.torch import save_file

    from morphformer.model import Pi05Policy, get_config
    from morphformer.model.convert import lerobot_key

    torch.manual_seed(0)
    base = Pi05Policy(get_config("tiny"))  # a pi0.5 checkpoint in LeRobot's key layout
    save_file({lerobot_key(k): v.contiguous() for k, v in base.state_dict().items()}, tmp_path / "model.safetensors")
    policy = MorphPi05Policy(
        _so101_config(finetune="apft", kinematic_tokens=True, film=True, pretrained_pi05=str(tmp_path))
    )
    trainable = {n for n, p in policy.named_parameters() if p.requires_grad}
    assert trainable and not any(n.startswith(("model.vision.", "model.projector.", "model.vlm.")) for n in trainable)
    assert any(n.startswith("model.morphology.") for n in trainable) and any(
        n.startswith("model.expert.") for n in trainable
    )
    assert len(policy.get_optim_params()) == len(trainable)
    for key, value in base.state_dict().items():
        torch.testing.assert_close(policy.model.state_dict()[key], value, rtol=0, atol=0, msg=key)


def test_the_paligemma_sentencepiece_tokenizer_is_a_policy_flag(tmp_path):
    """--policy.tokenizer=<tokenizer.model or hub id>: prompts are SentencePiece ids, as pretrained pi0.5 expects."""
    from lerobot_policy_morphformer.modeling_morph_pi05 import MorphPi05Policy

    from morphformer.data.tokenizer import SentencePieceTokenizer
    from morphformer.data.transforms import build_prompt
    from morphformer.testing.sentencepiece_model import write_sentencepiece_model

    model_file = write_sentencepiece_model(tmp_path, "pick the orange")
    policy = MorphPi05Policy(_so101_config(tokenizer=str(model_file)))
    assert policy.config.prompt_words == []  # no word vocabulary is built
    batch = {
        "observation.state": torch.zeros(2, 6),
        "observation.images.front": torch.rand(2, 3, 32, 32),
        "task": ["pick the orange"] * 2,
        "action": torch.zeros(2, 16, 6),
    }
    obs, _ = policy._inputs(batch)
    expected = SentencePieceTokenizer(model_file).encode(build_prompt("pick the orange", torch.zeros(6).numpy(), 256))
    assert obs.tokens[0, : len(expected)].tolist() == expected and not obs.token_mask[0, len(expected) :].any()
    loss, _ = policy.forward(batch)
    assert torch.isfinite(loss)


def test_a_saved_policy_loads_after_the_model_preset_changed_and_its_description_is_gone(tmp_path, monkeypatch):
    """config.json holds the complete model config and the resolved robot: from_pretrained reads neither
    morphformer's model presets nor the robot's description file."""
    import shutil

    from lerobot_policy_morphformer.modeling_morph_pi05 import MorphPi05Policy

    from morphformer.embodiment import BUILTIN_EMBODIMENTS
    from morphformer.model import configuration

    robot = tmp_path / "my_so101.urdf"
    shutil.copy(BUILTIN_EMBODIMENTS["so101"], robot)
    torch.manual_seed(0)
    policy = MorphPi05Policy(_so101_config(embodiment=str(robot), kinematic_tokens=True, topology="mix", film=True))
    policy.save_pretrained(tmp_path / "saved")
    batch = {
        "observation.state": torch.zeros(1, 6),
        "observation.images.front": torch.full((1, 3, 32, 32), 0.5),
        "task": ["pick"],
    }
    noise = torch.randn(1, 16, 32, generator=torch.Generator().manual_seed(0))

    def act(p):
        obs, emb = p.eval()._inputs(batch)
        return p.model.sample_actions(obs, emb, noise=noise)

    expected = act(policy)
    robot.unlink()
    tiny = configuration.PRESETS["tiny"]
    monkeypatch.setitem(
        configuration.PRESETS,
        "tiny",
        tiny.replace(vocab_size=1024, horizon=32, vision=configuration.PRESETS["small"].vision),
    )
    loaded = MorphPi05Policy.from_pretrained(tmp_path / "saved")
    assert loaded.model_config == policy.model_config and loaded.embodiment.joint_names == policy.embodiment.joint_names
    torch.testing.assert_close(act(loaded), expected, rtol=0, atol=0)
    loaded.config.chunk_size = 8  # a saved policy keeps its model: a changed flag is refused, not ignored
    with pytest.raises(ValueError, match="horizon differ from the saved policy's model"):
        MorphPi05Policy(loaded.config)
