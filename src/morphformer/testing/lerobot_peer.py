"""LeRobot 0.6.1's pi0.5 at our config's sizes: the real peer for parity tests and benchmarks.

LeRobot takes its Gemma sizes from a variant table (`get_gemma_config`: gemma_300m / gemma_2b)
and its vision tower from transformers' default PaliGemma config (SigLIP So400m); neither has a
small entry, and its smallest runnable model (gemma_2b + So400m) needs ~14 GB. `lerobot_sizes`
patches exactly those two tables to a `Pi05Config`'s depths and widths while LeRobot's own
constructors run; everything LeRobot computes stays its own code.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING
from unittest import mock

from morphformer.model.configuration import Pi05Config

if TYPE_CHECKING:
    from lerobot.policies.pi05.configuration_pi05 import PI05Config


@contextmanager
def lerobot_sizes(config: Pi05Config) -> Iterator[None]:
    """Within the block, LeRobot's `modeling_pi05` builds models with `config`'s sizes."""
    from lerobot.policies.pi05 import modeling_pi05
    from transformers import CONFIG_MAPPING, PaliGemmaConfig

    def gemma(variant: str) -> modeling_pi05.GemmaConfig:
        c = config.vlm if variant == "gemma_2b" else config.expert
        return modeling_pi05.GemmaConfig(c.width, c.depth, c.mlp_dim, c.num_heads, c.num_kv_heads, c.head_dim)

    def paligemma() -> PaliGemmaConfig:
        paligemma_config = PaliGemmaConfig()
        paligemma_config.vision_config.num_hidden_layers = config.vision.depth
        return paligemma_config

    with (
        mock.patch.object(modeling_pi05, "get_gemma_config", gemma),
        mock.patch.object(modeling_pi05, "CONFIG_MAPPING", {"paligemma": paligemma, "gemma": CONFIG_MAPPING["gemma"]}),
    ):
        yield


def lerobot_config(config: Pi05Config, **overrides) -> PI05Config:
    """LeRobot's `PI05Config` with `config`'s image size and horizon, on CPU (+ field overrides)."""
    from lerobot.policies.pi05.configuration_pi05 import PI05Config

    size = config.vision.image_size
    fields = dict(image_resolution=(size, size), chunk_size=config.horizon, n_action_steps=config.horizon, device="cpu")
    return PI05Config(**(fields | overrides))
