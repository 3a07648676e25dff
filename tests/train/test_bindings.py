"""Bind-time warnings: an environment state narrower than the model's slot, and joint axes that all read the same."""

import dataclasses
import math
import warnings

import numpy as np
import pytest

from morphformer.data.dataset import DatasetSpec
from morphformer.data.normalize import EmbodimentStats
from morphformer.data.tokenizer import WordTokenizer
from morphformer.embodiment import load_embodiment
from morphformer.model.configuration import MORPHOLOGY_VARIANTS
from morphformer.model.configuration import get_config as model_config
from morphformer.train import bindings
from morphformer.train.config import TrainConfig


def _stats(env_dim: int) -> EmbodimentStats:
    rng = np.random.default_rng(0)
    return EmbodimentStats.from_arrays(
        {
            "state": rng.normal(size=(50, 6)),
            "action": rng.normal(size=(50, 6)),
            "env_state": rng.normal(size=(50, env_dim)),
        }
    )


def _transform(env_dim: int, model):
    config = TrainConfig(model=model, image_slots=(), datasets=(DatasetSpec("local/x", "so101"),))
    tokenizer = WordTokenizer.from_tasks(["pick"])
    return bindings.make_transform(
        config, model, tokenizer, {"so101": _stats(env_dim)}, {"so101": load_embodiment("so101")}
    )


def test_a_narrower_environment_state_warns_that_it_is_zero_padded():
    with pytest.warns(
        UserWarning, match=r"'so101'.* 6 values and the model's env_state_dim is 14; the last 8 are zero-padded"
    ):
        transform = _transform(6, model_config("tiny", state_token=True, env_state_dim=14))
    assert transform.env_state_dim == 14
    with pytest.warns(UserWarning, match="localization_dim is 14"):
        _transform(6, model_config("tiny", localization_dim=14))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _transform(14, model_config("tiny", state_token=True, env_state_dim=14))  # the slot's own size
        _transform(6, model_config("tiny"))  # no slot: nothing is padded


def _arm(path, axes_and_rpy):
    """A 3-joint chain; each joint (rpy of its frame, axis as written)."""
    links = "".join(f'<link name="l{i}"/>' for i in range(len(axes_and_rpy) + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 0.1" rpy="{rpy}"/><axis xyz="{axis}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i, (rpy, axis) in enumerate(axes_and_rpy)
    )
    path.write_text(f'<robot name="{path.stem}">{links}{joints}</robot>')
    return str(path)


def _bind(robot: str, variant: str, axis_frame: str = "joint") -> None:
    morphology = dataclasses.replace(MORPHOLOGY_VARIANTS[variant], axis_frame=axis_frame)
    model = model_config("tiny").replace(morphology=morphology)
    bindings.load_embodiments(TrainConfig(model=model, datasets=(DatasetSpec("local/x", robot),)))


def test_joint_axes_that_all_read_the_same_warn_under_film(tmp_path):
    half = math.pi / 2
    rotated = _arm(tmp_path / "rotated.urdf", [("0 0 0", "0 0 1"), (f"{-half} 0 0", "0 0 1"), (f"0 {half} 0", "0 0 1")])
    with pytest.warns(UserWarning, match=r"'rotated': every joint axis reads \(0.0, 0.0, 1.0\).*axis_frame=base"):
        _bind(rotated, "kt_mix_film")
    plain = _arm(tmp_path / "plain.urdf", [("0 0 0", "0 0 1"), ("0 0 0", "0 1 0"), ("0 0 0", "1 0 0")])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _bind(rotated, "kt_mix_film", axis_frame="base")  # the base frame tells the joints apart
        _bind(rotated, "kt_mix")  # no FiLM: the descriptors are not read
        _bind(plain, "kt_mix_film")
        _bind("panda", "kt_mix_film")  # its arm's 7 axes read z, its finger's y: not every one the same
