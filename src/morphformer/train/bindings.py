"""A run's robots and its one transform, from its config: each dataset's `embodiment` (a built-in
name or a description path) resolved to an Embodiment, and the PolicyTransform (tokenizer,
normalisation, cameras, action spaces) that training and the deployable policy both apply.
"""

from __future__ import annotations

import warnings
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
    warn_padded_env_state(norm_stats, model_config)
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


def warn_padded_env_state(norm_stats: Mapping[str, EmbodimentStats], model_config: Pi05Config) -> None:
    """An environment state narrower than the model's slot (`env_state_dim`, or `localization_dim`
    for a localisation target) is zero-padded to it: legal, and a silent mistake when the preset's
    slot was sized for another environment, so it is said once per robot."""
    width = model_config.env_state_dim or model_config.localization_dim
    for name, stats in norm_stats.items():
        if width and stats.env_state is not None and stats.env_state.dim < width:
            field = "env_state_dim" if model_config.env_state_dim else "localization_dim"
            warnings.warn(
                f"embodiment {name!r}: its environment state has {stats.env_state.dim} values and the model's "
                f"{field} is {width}; the last {width - stats.env_state.dim} are zero-padded "
                f"(set --model.{field}={stats.env_state.dim} to size the slot to it)",
                stacklevel=2,
            )


def warn_uniform_axes(embodiment: Embodiment, model_config: Pi05Config) -> None:
    """FiLM reads each joint's axis from its descriptor; when every action joint's axis reads the same in
    its own frame (an MJCF that writes every axis as z in rotated bodies), those columns tell FiLM nothing."""
    morphology = model_config.morphology
    axes = {joint.axis for joint in embodiment.joints}
    if morphology.film and morphology.axis_frame == "joint" and len(embodiment.joints) > 1 and len(axes) == 1:
        warnings.warn(
            f"embodiment {embodiment.name!r}: every joint axis reads {axes.pop()} in its joint frame, so FiLM sees "
            "no axis information; set --model.morphology.axis_frame=base to read the axes in the base frame "
            "(docs/design/embodiment.md)",
            stacklevel=2,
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
            warn_uniform_axes(out[spec.embodiment], model_config)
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
