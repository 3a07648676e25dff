"""Run by tests/train/test_fsdp.py under torchrun (2 gloo processes): the gradients of the tiny
policy sharded by `train.fsdp.shard`, with and without gradient checkpointing, equal the
unsharded model's, under Full-FT and AP-FT (frozen prefix: its sharded layers then run forward
only), also when process 1 built its model on the meta device (as the trainer does) and gets its
shards from process 0. Exits non-zero on a mismatch."""

import contextlib
import sys
from pathlib import Path

import torch
import torch.distributed as dist

sys.path.insert(0, str(Path(__file__).parents[1] / "model"))
from test_pi05 import B, actions_and_dims, make_obs, make_policy

from morphformer.train.fsdp import full_state, shard


class SummedLoss(torch.nn.Module):
    def __init__(self, policy):
        super().__init__()
        self.policy = policy

    def forward(self, obs, actions, dims, noise, time):
        return self.policy.compute_loss(obs, actions, dims, noise=noise, time=time).sum()


def gradients(sharded: bool, checkpointing: bool, frozen_prefix: bool, meta: bool = False) -> dict[str, torch.Tensor]:
    """Every process gets the same batch, so FSDP's averaged gradients equal one process's.
    `meta`: process 1 builds its model on the meta device."""
    with torch.device("meta") if meta and dist.get_rank() == 1 else contextlib.nullcontext():
        policy = make_policy(gradient_checkpointing=checkpointing).train()
    for name, param in policy.named_parameters():
        param.requires_grad_(not (frozen_prefix and name.startswith(("vision.", "projector.", "vlm."))))
    actions, dims = actions_and_dims(policy)
    noise, time = (
        torch.randn(B, policy.config.horizon, 32, generator=torch.Generator().manual_seed(5)),
        torch.tensor([0.3, 0.8]),
    )
    root = SummedLoss(policy)
    if sharded:
        shard(root, policy, torch.device("cpu"))
    root(make_obs(policy), actions, dims, noise, time).backward()
    return full_state({n: p.grad for n, p in policy.named_parameters() if p.requires_grad}, keep=True)


dist.init_process_group("gloo")
compared = 0
for frozen_prefix in (False, True):
    reference = gradients(sharded=False, checkpointing=False, frozen_prefix=frozen_prefix)
    for checkpointing, meta in ((False, False), (True, False), (False, True)):
        sharded = gradients(sharded=True, checkpointing=checkpointing, frozen_prefix=frozen_prefix, meta=meta)
        assert sharded.keys() == reference.keys()
        for name, grad in reference.items():
            case = f"{name} (checkpointing={checkpointing}, frozen_prefix={frozen_prefix}, meta={meta})"
            torch.testing.assert_close(sharded[name], grad, atol=1e-6, rtol=1e-5, msg=case)
        compared += len(reference)
print(f"rank {dist.get_rank()}: {compared} gradients equal", flush=True)
dist.destroy_process_group()
