"""Attention masks of the pi0.5 sequence extended with kinematic tokens
(docs/design/morphology.md, "Attention mask").

The sequence is [prefix (images + prompt), P | action tokens, H | kinematic tokens, N]; the suffix
is actions + KT. Masks are additive float tensors for `scaled_dot_product_attention`: 0 where a
query may attend, `topology.blocked_value(dtype)` (finite) where not, plus the learned topology
bias inside the KT->KT block.
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import Tensor

from morphformer.model.topology import additive_mask, blocked_value

PREFIX, ACTION, KINEMATIC = 0, 1, 2  # token groups


def prefix_mask(prefix_valid: Tensor, dtype: torch.dtype) -> Tensor:
    """prefix_valid [b, P] bool (False = padding) -> [b, 1, P, P], the mask of the prefix pass (every VLM layer).

    The p-rows and p-columns of `attention_masks`: one bidirectional block over the valid tokens; a
    padded token is blocked as a key, and its own row keeps only its diagonal.
    """
    eye = torch.eye(prefix_valid.shape[1], dtype=torch.bool, device=prefix_valid.device)
    allowed = (prefix_valid[:, :, None] & prefix_valid[:, None, :]) | eye  # [b, P, P]
    return additive_mask(allowed, dtype)[:, None]


def attention_masks(
    prefix_valid: Tensor,
    *,
    num_actions: int,
    kt_valid: Tensor | None,
    kt_biases: list[Tensor | None],
    kt_attend_actions: bool,
    actions_attend_kt: bool = True,
    queries: Literal["all", "suffix"],
    dtype: torch.dtype,
) -> list[Tensor]:
    """Per-layer additive masks [b, heads|1, Q, P+H+N]; layers with the same bias share one tensor.

    prefix_valid [b, P] bool (False = padding); num_actions H; kt_valid [b, N] bool (False = a padded
    joint's token) or None for the vanilla model (N = 0); kt_biases: one entry per layer, None or a
    KT->KT bias [b, heads|1, N, N] from `Morphology.layer_biases`. queries="all" gives the rows of
    the whole sequence (Q = P+H+N: the mask picture); "suffix" the rows of actions + KT only
    (Q = H+N: the suffix pass, over the prefix's cached K/V, in training and sampling); the keys
    are always the whole sequence. The prefix pass uses `prefix_mask`.

    Worked example (1 = attend, . = blocked): prefix p p (no padding), H = 2, three joints in a
    chain 0 - 1 - 2 with G = 1, M = 0 (one token k_j each), queries="all", kt_attend_actions=True:

              p p a a k0 k1 k2
        p   [[1 1 . . .  .  . ]      prefix: one bidirectional block, never sees the suffix
        p    [1 1 . . .  .  . ]
        a    [1 1 1 1 1  1  1 ]      actions: prefix + every suffix token (incl. KT)
        a    [1 1 1 1 1  1  1 ]
        k0   [1 1 1 1 #  #  # ]      KT: prefix + actions + the KT->KT block # below
        k1   [1 1 1 1 #  #  # ]
        k2   [1 1 1 1 #  #  # ]]

    The KT->KT block # per topology kind (B^(l)_ij added to the logits of query joint i, key j):

        none      full (every layer)   mix                      soft (SPD table)       adj_* (s > 0)
        [[1 1 1]  [[1 1 .]             even layers: as full     [[t0 t1 t2]            [[0  0 -s]
         [1 1 1]   [1 1 1]             odd layers:  as none      [t1 t0 t1]             [0  0  0]
         [1 1 1]]  [. 1 1]]                                      [t2 t1 t0]]            [-s 0  0]]

    With G * (1 + M) tokens per joint each entry becomes a G(1+M) x G(1+M) block (joint-major order).
    kt_attend_actions=False blanks the a-columns of the k-rows; actions_attend_kt=False the
    k-columns of the a-rows (the gated readout, `Pi05Config.morphology.kt_gate`, reads them instead). A padded joint (say joint 2) is
    blocked as a key for every row, and its own row keeps only its diagonal so that no row is fully
    blocked (a finite fully blocked row would average all keys; its output is never read):

              p p a a k0 k1 k2
        k1   [1 1 1 1 1  1  . ]
        k2   [. . . . .  .  1 ]

    queries="suffix" returns exactly the a- and k-rows of queries="all". Padded prefix tokens are
    treated the same way: blocked as keys, their own rows keep only their diagonal.
    """
    if queries not in ("all", "suffix"):
        raise ValueError(f"queries must be 'all' or 'suffix', got {queries!r}")
    b, num_prefix = prefix_valid.shape
    device = prefix_valid.device
    num_kt = 0 if kt_valid is None else kt_valid.shape[1]
    suffix_valid = [torch.ones(b, num_actions, dtype=torch.bool, device=device)]
    if kt_valid is not None:
        suffix_valid.append(kt_valid.to(torch.bool))
    key_valid = torch.cat([prefix_valid.to(torch.bool), *suffix_valid], dim=1)  # [b, K]
    num_keys = key_valid.shape[1]

    group = torch.cat(
        [
            torch.full((num_prefix,), PREFIX, device=device),
            torch.full((num_actions,), ACTION, device=device),
            torch.full((num_kt,), KINEMATIC, device=device),
        ]
    )
    # rules[query group, key group]: may a query of that group see a key of that group?
    rules = torch.tensor(
        [[True, False, False], [True, True, actions_attend_kt], [True, kt_attend_actions, True]],
        dtype=torch.bool,
        device=device,
    )
    first_query = 0 if queries == "all" else num_prefix
    query_index = torch.arange(first_query, num_keys, device=device)  # [Q]
    key_index = torch.arange(num_keys, device=device)
    query_valid = key_valid[:, query_index]  # [b, Q]
    allowed = rules[group[query_index]][:, group] & key_valid[:, None, :] & query_valid[:, :, None]  # [b,Q,K]
    allowed = allowed | (query_index[:, None] == key_index[None, :])  # every row keeps its diagonal

    blocked = torch.full((), blocked_value(dtype), dtype=dtype, device=device)
    base = additive_mask(allowed, dtype)[:, None]  # [b, 1, Q, K]
    kt_allowed = allowed[:, None, -num_kt:, -num_kt:] if num_kt else None  # [b, 1, N, N]

    masks_by_bias: dict[int, Tensor] = {}
    masks = []
    for bias in kt_biases:
        if bias is None:
            masks.append(base)
            continue
        if id(bias) not in masks_by_bias:
            if kt_allowed is None:
                raise ValueError("a KT->KT bias was given without kinematic tokens (kt_valid is None)")
            mask = base.expand(b, bias.shape[1], -1, -1).clone()
            mask[:, :, -num_kt:, -num_kt:] = torch.where(kt_allowed, bias.to(dtype), blocked)
            masks_by_bias[id(bias)] = mask
        masks.append(masks_by_bias[id(bias)])
    return masks
