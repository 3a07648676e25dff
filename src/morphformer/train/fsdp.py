"""FSDP2 (`torch.distributed.fsdp.fully_shard`) for full-size training: `fsdp: true`.

Sharding units: each SigLIP encoder layer, each VLM layer, each action-expert layer, and the root
(`LossModel`: embeddings, projector, action/time projections, morphology modules, final norms).
The layer loop of `model/pi05.py` calls a Gemma layer's `qkv` and `finish`, not its `forward`,
so both are registered as FSDP forward methods: each call gathers that layer's parameters and
frees them after it (they are gathered again for backward, in the layers that get gradients:
under AP-FT the frozen prefix runs forward only).

Only the main process needs the full weights: the trainer builds the model on the `meta` device in
the others, and `shard` fills every process's shards from the main process's weights
(`set_model_state_dict` with `broadcast_from_rank0`), so host memory holds one full model, not one
per process.

Checkpoints stay the unsharded format of a single process: `full_state` gathers weights,
optimizer state and EMA to the main process before it writes. On resume the weights come from the
main process as above, and `shard_like` cuts the checkpoint's full EMA and optimizer tensors into
this process's shards. Any checkpoint therefore resumes
under FSDP, DDP or one process alike.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.distributed as dist
from torch import Tensor, nn
from torch.distributed.checkpoint.state_dict import StateDictOptions, set_model_state_dict
from torch.distributed.device_mesh import init_device_mesh
from torch.distributed.fsdp import fully_shard, register_fsdp_forward_method
from torch.distributed.tensor import DTensor, distribute_tensor
from torch.utils._pytree import tree_map_only

from morphformer.model import Pi05Policy

GEMMA_LAYER_METHODS = ("qkv", "finish")  # what the layer loop calls instead of forward


def shard(root: nn.Module, policy: Pi05Policy, device: torch.device) -> None:
    """Shards `policy` (inside `root`, the module whose forward computes the loss) over all processes, in place.

    The weights are process 0's: the other processes' models may be on the `meta` device (they are
    allocated here) or hold other values (overwritten). Parameters become DTensors: build the
    optimizer and the EMA after this call.
    """
    weights = root.state_dict() if dist.get_rank() == 0 else {}
    mesh = init_device_mesh(device.type, (dist.get_world_size(),))
    for layer in policy.vision.layers:
        fully_shard(layer, mesh=mesh)
    for layer in [*policy.vlm.layers, *policy.expert.layers]:
        fully_shard(layer, mesh=mesh)
        for method in GEMMA_LAYER_METHODS:
            register_fsdp_forward_method(layer, method)
    fully_shard(root, mesh=mesh)
    if any(p.is_meta for p in root.parameters()):
        root.to_empty(device=device)
    options = StateDictOptions(full_state_dict=True, broadcast_from_rank0=True)
    set_model_state_dict(root, weights, options=options)


def full_state(tree: Any, keep: bool) -> Any:
    """Every DTensor leaf of a (nested dict/list) state -> its full tensor on the CPU.

    A collective: every process calls it on states of the same structure. `keep=False` (the
    processes that do not write) drops each tensor as soon as it is gathered. Plain tensors pass
    through, so this is the identity without FSDP.
    """

    def gather(t: DTensor) -> Tensor | None:
        full = t.full_tensor()
        return full.cpu() if keep else None

    return tree_map_only(DTensor, gather, tree)


def shard_like(full: Tensor, param: Tensor) -> Tensor:
    """A full tensor of a checkpoint (weights-shaped EMA or optimizer state) -> this process's
    shard, placed like `param`; unchanged when `param` is not sharded or the shapes differ
    (AdamW's scalar `step`). Every process holds the full tensor, so nothing is sent."""
    if not isinstance(param, DTensor) or full.shape != param.shape:
        return full
    return distribute_tensor(full.to(param.device), param.device_mesh, param.placements, src_data_rank=None)


def shard_optimizer_state(state: dict, params: list[Tensor]) -> dict:
    """`optimizer.state_dict()` of full tensors -> the same with each tensor sharded like its parameter
    (`params`: the optimizer's parameters in order, over its parameter groups)."""
    per_param = {i: {k: shard_like(v, params[i]) for k, v in s.items()} for i, s in state["state"].items()}
    return {**state, "state": per_param}
