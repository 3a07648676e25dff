"""The deployable policy: a checkpoint folder in, `RobotPolicy` out (raw robot observations in,
action chunks in robot units out). Evaluation, the policy server and users' own code get a policy
here; nothing of the trainer is loaded.

`load_policy(dir)` accepts a step folder or a run folder (then its latest step). Loading reads
nothing but that folder (train/checkpoint.py: the layout, and why nothing in it can run code),
and every file of it is validated first (train/checkpoint_check.py).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from morphformer.data.actions import COMMAND_MODE
from morphformer.data.transforms import PolicyTransform, collate
from morphformer.embodiment import Embodiment, EmbodimentBatch
from morphformer.errors import ConfigError
from morphformer.model import Pi05Policy
from morphformer.train.bindings import make_transform
from morphformer.train.checkpoint import load_into
from morphformer.train.checkpoint_check import validate_checkpoint


@dataclass
class RobotPolicy:
    """A trained policy for robots: raw observations in, action chunks in robot units out.

    obs = {"state": [J], "images": {camera: HxWx3 uint8}, "task": str} (+ "environment_state" [E] on
    the state track; the sim env's keys). The chunks are what the robot is sent, in its action space
    (`action_space`: joint velocities for a `velocity` binding, position targets otherwise).
    """

    model: Pi05Policy
    transform: PolicyTransform
    embodiments: dict[str, Embodiment]  # by Embodiment.name
    default_embodiment: str | None
    device: torch.device
    step: int

    def _embodiment(self, name: str | None) -> Embodiment:
        name = name or self.default_embodiment
        if name is None:
            raise ConfigError(f"this checkpoint drives {sorted(self.embodiments)}: pass embodiment=<one of them>")
        if name not in self.embodiments:
            raise ConfigError(
                f"embodiment {name!r} is not one this checkpoint was trained on ({', '.join(self.embodiments)})"
            )
        return self.embodiments[name]

    @torch.no_grad()
    def infer_batch(
        self,
        observations: Sequence[Mapping[str, Any]],
        embodiment: str | None = None,
        noise: torch.Tensor | None = None,
    ) -> np.ndarray:
        """b observations of one embodiment -> actions [b, H, J] float32 in robot units."""
        emb = self._embodiment(embodiment)
        items = [self.transform(dict(obs), emb.name) for obs in observations]
        batch = collate(items, EmbodimentBatch.from_embodiments([emb])).to(self.device)
        noise = None if noise is None else noise.to(self.device)
        actions = self.model.sample_actions(batch.obs, batch.emb, noise=noise)[..., : emb.num_joints]
        states = np.stack([np.asarray(obs["state"], np.float32) for obs in observations])
        return self.transform.robot_actions(actions.float().cpu().numpy(), states, emb.name)

    @property
    def reads_images(self) -> bool:
        return bool(self.transform.image_slots)

    def command_mode(self, embodiment: str | None = None) -> str:
        """What the chunks are: "velocity" (joint velocities) or "absolute" (position targets; also for `delta`)."""
        space = self.transform.action_spaces.get(self._embodiment(embodiment).name)
        return "absolute" if space is None else COMMAND_MODE[space.kind]

    def env_state_dim(self, embodiment: str | None = None) -> int:
        """E of the environment state the policy reads for this embodiment (0: it reads none)."""
        transform, name = self.transform, self._embodiment(embodiment).name
        env_state = transform.norm_stats[name].env_state
        reads = transform.env_state_dim or transform.env_state_in_prompt
        return env_state.dim if reads and env_state is not None else 0

    def infer(self, obs: Mapping[str, Any], embodiment: str | None = None, seed: int | None = None) -> np.ndarray:
        """One observation -> actions [H, J] float32 in robot units; `seed` fixes the sampling
        noise (the same observation and seed give the same actions)."""
        noise = None
        if seed is not None:
            shape = (1, self.model.config.horizon, self.model.config.max_action_dim)
            noise = torch.randn(shape, generator=torch.Generator().manual_seed(seed))
        return self.infer_batch([obs], embodiment, noise)[0]


def load_policy(
    checkpoint_dir: str | Path, device: str | torch.device = "cpu", embodiment: str | None = None, use_ema: bool = True
) -> RobotPolicy:
    """A step or run folder -> RobotPolicy (EMA weights when the checkpoint has them and `use_ema`)."""
    checkpoint = validate_checkpoint(Path(checkpoint_dir))  # every file, before a model is built
    # Self-contained: the model is the saved config's (no preset is looked up) and the robots are
    # the resolved ones in embodiments.json (no description file is read).
    config, by_key = checkpoint.config, checkpoint.embodiments
    model_config = config.model.replace(gradient_checkpointing=False)
    model = Pi05Policy(model_config)
    load_into(model, checkpoint.weights, checkpoint.directory)
    if use_ema and checkpoint.ema is not None:
        load_into(model, checkpoint.ema, checkpoint.directory, strict=False)
    model.to(device).eval()
    transform = make_transform(config, model_config, checkpoint.tokenizer, checkpoint.norm_stats, by_key)
    embodiments = {e.name: e for e in by_key.values()}
    if embodiment is not None and embodiment not in embodiments:
        raise ConfigError(
            f"embodiment {embodiment!r}: checkpoint {checkpoint.directory} was trained on {', '.join(embodiments)}"
        )
    default = embodiment or (next(iter(embodiments)) if len(embodiments) == 1 else None)
    return RobotPolicy(model, transform, embodiments, default, torch.device(device), checkpoint.step)
