"""Pre/post-processors: LeRobot's default pipeline (rename, batch, device, quantile normalise
state and action; unnormalise actions). The prompt is built and tokenised in the policy, from
the normalised state (pi0.5 writes the discretised state into the prompt)."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from lerobot_policy_morphformer.configuration_morph_pi05 import MorphPi05Config


def make_morph_pi05_pre_post_processors(
    config: MorphPi05Config, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]], PolicyProcessorPipeline[PolicyAction, PolicyAction]
]:
    return make_default_pre_post_processors(config, dataset_stats, normalizer_device=config.device)
