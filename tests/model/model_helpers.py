"""Helpers of the model tests: reading the policy's attention from outside the model.

`Pi05Policy` returns velocities only. Tests that check what a layer attends to wrap the one
attention call of every layer (`pi05.attention`) and turn off the skipping of unread last-layer
rows (`run_layers(rows=...)`), so every row of every layer is computed and recorded.
"""

import contextlib
from collections.abc import Iterator
from unittest import mock

import torch
import torch.nn.functional as F

from morphformer.embodiment.core import EmbodimentBatch
from morphformer.model import Observation, Pi05Policy, pi05


@contextlib.contextmanager
def every_row() -> Iterator[None]:
    """Inside: `run_layers` computes every row at the last layer, as a plain transformer does."""
    run_layers = Pi05Policy.run_layers
    with mock.patch.object(
        Pi05Policy, "run_layers", lambda self, *args, rows=None, **kw: run_layers(self, *args, **kw)
    ):
        yield


@contextlib.contextmanager
def recorded_attention() -> Iterator[list[torch.Tensor]]:
    """Inside: each `pi05.attention` call appends softmax(q k^T / sqrt(hd) + mask) [b, h, Q, K], the
    probabilities SDPA uses, computed explicitly in float32. Calls run in order: the prefix pass's
    layers, then the suffix pass's."""
    probs: list[torch.Tensor] = []
    attention = pi05.attention

    def recording(q, k, v, mask, kt_rows):
        keys = k.float().repeat_interleave(q.shape[1] // k.shape[1], dim=1)  # GQA: one key head per query head
        logits = q.float() @ keys.transpose(-1, -2) * q.shape[-1] ** -0.5
        probs.append(torch.softmax(logits + mask.float(), dim=-1))
        return attention(q, k, v, mask, kt_rows)

    with mock.patch.object(pi05, "attention", recording):
        yield probs


def forward_with_attention(
    policy: Pi05Policy, obs: Observation, x_t: torch.Tensor, time: torch.Tensor, emb: EmbodimentBatch | None
) -> tuple[list[torch.Tensor], torch.Tensor]:
    """`forward_velocity` with every row computed -> (per layer: attention probabilities over the whole
    sequence [b, heads, P+S, P+S], v_t). The prefix rows' suffix columns are 0: the prefix pass never
    sees the suffix."""
    with every_row(), recorded_attention() as probs:
        v_t = policy.forward_velocity(obs, x_t, time, emb)
    depth = policy.config.vlm.depth
    prefix, suffix = probs[:depth], probs[depth:]
    rows = zip(prefix, suffix, strict=True)
    return [torch.cat([F.pad(p, (0, s.shape[2])), s], dim=2) for p, s in rows], v_t
