"""Run by tests/train/test_fsdp.py under torchrun (2 gloo processes): the gradients of the tiny
policy sharded by `train.fsdp.shard`, with and without gradient checkpointing, equal the
unsharded model's. Exits non-zero on a mismatch."""

import sys
from pathlib import Path

import torch
import torch.distributed as dist

sys.path.insert(0, str(Path(__file__).parents[1] / "model"))
from test_pi05 import B, actions_and_dims, make_obs, make_policy  # noqa: E402

from morphformer.train.fsdp import full_state, shard  # noqa: E402


class SummedLoss(torch.nn.Module):
    def __init__(self, policy):
        super().__init__()
        self.policy = policy

    def forward(self, obs, actions, dims, noise, time):
        return self.policy.compute_loss(obs, actions, dims, noise=noise, time=time).sum()


def gradients(sharded: bool, checkpointing: bool) -> dict[str, torch.Tensor]:
    """Every process gets the same batch, so FSDP's averaged gradients equal one process's."""
    policy = make_policy(gradient_checkpointing=checkpointing).train()
    actions, dims = actions_and_dims(policy)
    noise, time = torch.randn(B, policy.config.horizon, 32, generator=torch.Generator().manual_seed(5)), torch.tensor([0.3, 0.8])
    root = SummedLoss(policy)
    if sharded:
        shard(root, policy, torch.device("cpu"))
    root(make_obs(policy), actions, dims, noise, time).backward()
    return full_state({n: p.grad for n, p in policy.named_parameters()}, keep=True)


dist.init_process_group("gloo")
reference = gradients(sharded=False, checkpointing=False)
for checkpointing in (False, True):
    sharded = gradients(sharded=True, checkpointing=checkpointing)
    for name, grad in reference.items():
        torch.testing.assert_close(sharded[name], grad, atol=1e-6, rtol=1e-5, msg=f"{name} (checkpointing={checkpointing})")
print(f"rank {dist.get_rank()}: {len(reference)} gradients equal", flush=True)
dist.destroy_process_group()
