"""Action representations: what a robot/dataset binding's action vector means (docs/design/learning.md).

| kind       | dataset `action` column           | the model predicts                 | the robot is sent        |
|------------|-----------------------------------|------------------------------------|--------------------------|
| `absolute` | joint position targets            | the same                           | the same                 |
| `velocity` | joint velocities (DROID, 15 Hz)   | the same                           | the same (its runtime integrates) |
| `delta`    | joint position targets            | target - state at the chunk's start | `state + prediction`     |

The gripper dims stay absolute positions in all three (DROID's `gripper_position`, openpi's
`DeltaActions` mask). `delta` is openpi's DeltaActions/AbsoluteActions pair: every action of a
chunk is taken relative to the one state the chunk was predicted from. Normalisation statistics
are computed on what the model predicts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from morphformer.embodiment.core import Embodiment
from morphformer.errors import ConfigError

ActionKind = Literal["absolute", "velocity", "delta"]
ACTION_KINDS = ("absolute", "velocity", "delta")
GRIPPER_WORDS = ("gripper", "finger")  # a joint whose name says so is a gripper (kept absolute)
# What the robot (or the sim env's `action_mode`) is sent, and so what a dataset's action column holds.
COMMAND_MODE = {"absolute": "absolute", "delta": "absolute", "velocity": "velocity"}


def gripper_joints(embodiment: Embodiment) -> tuple[str, ...]:
    """The embodiment's gripper joints, by name (`panda_finger_joint1`, `gripper`, `left_gripper_joint`)."""
    return tuple(n for n in embodiment.joint_names if any(w in n.lower() for w in GRIPPER_WORDS))


@dataclass(frozen=True)
class ActionSpace:
    """kind, and relative: [J] bool, the dims that `delta` takes relative to the state (not the grippers)."""

    kind: ActionKind
    relative: np.ndarray

    @classmethod
    def of(cls, kind: str, embodiment: Embodiment, absolute_joints: tuple[str, ...] | None = None) -> ActionSpace:
        if kind not in ACTION_KINDS:
            raise ConfigError(
                f"action space {kind!r} of embodiment {embodiment.name!r}; choose from {', '.join(ACTION_KINDS)}"
            )
        absolute = gripper_joints(embodiment) if absolute_joints is None else tuple(absolute_joints)
        unknown = set(absolute) - set(embodiment.joint_names)
        if unknown:
            raise ConfigError(
                f"absolute_joints {sorted(unknown)} are not joints of {embodiment.name!r} ({', '.join(embodiment.joint_names)})"
            )
        return cls(kind, np.array([n not in absolute for n in embodiment.joint_names]))

    def to_model(self, actions: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Dataset actions [..., H, J] and the state they start from [..., J] -> what the model predicts."""
        if self.kind != "delta":
            return actions
        return actions - (state * self.relative)[..., None, :]

    def to_robot(self, actions: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The inverse of `to_model`: predictions [..., H, J] from state [..., J] -> robot commands."""
        if self.kind != "delta":
            return actions
        return (actions + (state * self.relative)[..., None, :]).astype(np.float32)
