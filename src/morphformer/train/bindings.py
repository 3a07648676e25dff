"""A run's robots and its one transform, from its config: each dataset's `embodiment` (a built-in
name or a description path) resolved to an Embodiment, and the PolicyTransform (tokenizer,
normalisation, cameras, action spaces) that training and the deployable policy both apply.
"""

from __future__ import annotations

from collections.abc import Mapping

from morphformer.data.actions import ActionSpace
from morphformer.data.normalize import EmbodimentStats
from morphformer.data.tokenizer import PromptTokenizer
from morphformer.data.transforms import PolicyTransform
from morphformer.embodiment import Embodiment, load_embodiment
from morphformer.embodiment.core import check_action_dims
from morphformer.errors import ConfigError
from morphformer.model import Pi05Config
from morphformer.model.configuration import size_of
from morphformer.train.config import TrainConfig


def make_transform(
    config: TrainConfig,
    model_config: Pi05Config,
    tokenizer: PromptTokenizer,
    norm_stats: dict[str, EmbodimentStats],
    embodiments: Mapping[str, Embodiment],
) -> PolicyTransform:
    """The one transform of a run; camera maps and action spaces come from the datasets bound to each embodiment."""
    cameras: dict[str, dict[str, str]] = {}
    spaces: dict[str, tuple[str, tuple[str, ...] | None]] = {}
    for spec in config.datasets:
        name = embodiments[spec.embodiment].name
        if cameras.setdefault(name, dict(spec.cameras)) != dict(spec.cameras):
            raise ConfigError(
                f"datasets of embodiment {name!r} map cameras differently; give them the same cameras mapping"
            )
        if spaces.setdefault(name, (spec.action_space, spec.absolute_joints)) != (
            spec.action_space,
            spec.absolute_joints,
        ):
            raise ConfigError(
                f"datasets of embodiment {name!r} have different action spaces; one embodiment has one (action_space, absolute_joints)"
            )
    by_name = {e.name: e for e in embodiments.values()}
    return PolicyTransform(
        tokenizer=tokenizer,
        norm_stats=norm_stats,
        image_size=model_config.vision.image_size,
        image_slots=tuple(config.image_slots),
        max_token_len=model_config.max_token_len,
        max_dim=model_config.max_action_dim,
        state_bins=model_config.state_bins,
        cameras=cameras,
        action_spaces={name: ActionSpace.of(kind, by_name[name], joints) for name, (kind, joints) in spaces.items()},
        env_state_dim=model_config.env_state_dim,
        env_state_in_prompt=model_config.env_state_in_prompt,
        localization_dim=model_config.localization_dim,
    )


def axis_frame_of(model_config: Pi05Config) -> str:
    """The descriptor axis frame the model is trained with (`MorphologyConfig.axis_frame` where the
    model config has it; the paper's "joint" otherwise)."""
    return model_config.morphology.axis_frame


def check_fits_model(embodiments: Mapping[str, Embodiment], model_config: Pi05Config) -> None:
    """Each robot has at most as many action joints as the model has action dims."""
    size = size_of(model_config)
    check_action_dims(
        list(embodiments.values()), model_config.max_action_dim, f"model {size or 'config'!r} (max_action_dim)"
    )


def load_embodiments(config: TrainConfig) -> dict[str, Embodiment]:
    """Dataset `embodiment` field (built-in name or path) -> Embodiment, one per distinct binding,
    checked against the model's action dims."""
    model_config = config.model
    out: dict[str, Embodiment] = {}
    selections: dict[str, tuple[str, ...] | None] = {}
    for spec in config.datasets:
        if spec.embodiment not in out:
            joints = list(spec.action_joints) if spec.action_joints else None
            out[spec.embodiment] = load_embodiment(
                spec.embodiment, action_joints=joints, axis_frame=axis_frame_of(model_config)
            )
            selections[spec.embodiment] = spec.action_joints
        elif selections[spec.embodiment] != spec.action_joints:
            raise ConfigError(
                f"embodiment {spec.embodiment!r} is bound with two action_joints selections; "
                "one embodiment has one normaliser and graph: use the same selection"
            )
    names = [e.name for e in out.values()]
    if len(set(names)) != len(names):
        raise ConfigError(f"datasets bind different descriptions with the same embodiment name ({', '.join(names)})")
    check_fits_model(out, model_config)
    return out
