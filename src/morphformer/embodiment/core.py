"""The Embodiment (one robot, as the policy sees it) and EmbodimentBatch (several, padded).

Paper §3: graph nodes are the action joints; `adjacency` is M_ij (Eq. adj_indicator, self
included), `spd` is d(i, j) (Eq. spd_def) with `SPD_UNREACHABLE` for pairs with no path, and
`descriptors` are the raw per-joint features s_j of Table 1 in `DESCRIPTOR_FEATURES` order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import torch

SPD_UNREACHABLE = -1  # marker in `spd` for pairs with no path; the model gives it its own bucket

DESCRIPTOR_FEATURES: tuple[str, ...] = (
    "type_pris",
    "type_rev",
    "ax",
    "ay",
    "az",
    "hard_lower",
    "hard_upper",
    "damping_log",
    "friction_anchor",
    "lateral_friction",
    "spinning_friction",
    "stiffness_log",
)

# Fixed standardisation of s_j, never per batch (docs/design/embodiment.md, "Standardisation"):
# centred on the built-in robots' typical values, with spreads that keep each feature O(1).
DESCRIPTOR_MEAN = np.array([0.1, 0.9, 0.0, 0.0, 0.0, -2.0, 2.0, 6.9, 0.5, 1.0, 0.1, 10.3])
DESCRIPTOR_STD = np.array([0.3, 0.3, 0.6, 0.6, 0.6, 1.5, 1.5, 2.0, 0.5, 0.5, 0.1, 2.0])


@dataclass(frozen=True)
class ContactParams:
    """PyBullet-style `<contact>` values of a link (what MuJoCo's URDF import ignores)."""

    lateral_friction: float
    spinning_friction: float
    rolling_friction: float
    stiffness: float
    damping: float
    friction_anchor: bool
    source: str  # "link", "robot" (first <contact> in the file), "mjcf" or "default"
    contact_cfm: float | None = None  # PyBullet's constraint-force mixing / error reduction, where given;
    contact_erp: float | None = None  # not descriptor features (Table 1), kept for simulators


@dataclass(frozen=True)
class Joint:
    """One action joint (one action dimension)."""

    name: str
    type: str  # "revolute" | "prismatic" | "continuous" (continuous: limits +-pi)
    axis: tuple[float, float, float]  # unit vector in the joint (parent) frame
    lower: float
    upper: float
    parent_link: str
    child_link: str
    contact: ContactParams
    axis_base: tuple[float, float, float] | None = None  # unit vector in the robot's base frame at q = 0 (frames.py)


@dataclass(frozen=True, eq=False)
class Embodiment:
    """A robot as the policy sees it: ordered action joints and their graph.

    adjacency:   [J, J] bool, M_ij: i == j or (i, j) an edge of the contracted kinematic tree.
    spd:         [J, J] int64 shortest-path distances, SPD_UNREACHABLE where no path.
    descriptors: [J, 12] float64 raw s_j, columns in DESCRIPTOR_FEATURES order, with the axis
                 columns in `axis_frame` ("joint": as the description writes it, the paper's;
                 "base": in the robot's base frame at the zero configuration).
    """

    name: str
    joints: tuple[Joint, ...]
    adjacency: np.ndarray
    spd: np.ndarray
    descriptors: np.ndarray
    source: Path | None = None
    cameras: tuple[str, ...] = field(default_factory=tuple)
    axis_frame: str = "joint"

    def in_axis_frame(self, axis_frame: str) -> Embodiment:
        """The same robot with its descriptors' axis columns in `axis_frame` ("joint" or "base")."""
        if axis_frame == self.axis_frame:
            return self
        from dataclasses import replace

        from morphformer.embodiment.descriptors import descriptor_matrix

        return replace(self, descriptors=descriptor_matrix(self.joints, axis_frame), axis_frame=axis_frame)

    @property
    def num_joints(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])


def check_action_dims(embodiments: list[Embodiment], action_dims: int, model: str = "the model") -> None:
    """Every robot must fit the model's action slots (one joint per action dim): a clear error at
    the binding of robot and model, instead of a reshape error deep inside the kinematic tokens."""
    from morphformer.errors import TooManyJointsError

    for e in embodiments:
        if e.num_joints > action_dims:
            raise TooManyJointsError(
                f"embodiment {e.name!r} has {e.num_joints} action joints, more than the {action_dims} action dims of {model}; "
                f"use a model with more action dims (--model.max_action_dim={e.num_joints}) "
                f"or drive at most {action_dims} of its joints (action_joints)"
            )


def standardise_descriptors(descriptors: np.ndarray) -> np.ndarray:
    """[..., 12] raw s_j -> fixed-statistics standardised s_j (FiLM's input)."""
    return (descriptors - DESCRIPTOR_MEAN) / DESCRIPTOR_STD


@dataclass(frozen=True)
class EmbodimentBatch:
    """Embodiments padded to a common J, as tensors the model consumes.

    joint_mask:  [b, J] bool, True for real joints.
    adjacency:   [b, J, J] bool (False wherever a padded joint is involved).
    spd:         [b, J, J] long (SPD_UNREACHABLE where unreachable or padded).
    descriptors: [b, J, 12] float32, standardised (zeros at padded joints).
    """

    names: tuple[str, ...]
    joint_mask: torch.Tensor
    adjacency: torch.Tensor
    spd: torch.Tensor
    descriptors: torch.Tensor

    @classmethod
    def from_embodiments(cls, embodiments: list[Embodiment], max_joints: int | None = None) -> EmbodimentBatch:
        import torch

        num = max(e.num_joints for e in embodiments)
        max_joints = num if max_joints is None else max_joints
        if max_joints < num:
            largest = max(embodiments, key=lambda e: e.num_joints)
            check_action_dims([largest], max_joints, f"this batch (max_joints={max_joints})")
        b = len(embodiments)
        joint_mask = np.zeros((b, max_joints), bool)
        adjacency = np.zeros((b, max_joints, max_joints), bool)
        spd = np.full((b, max_joints, max_joints), SPD_UNREACHABLE, np.int64)
        descriptors = np.zeros((b, max_joints, len(DESCRIPTOR_FEATURES)), np.float32)
        for i, e in enumerate(embodiments):
            n = e.num_joints
            joint_mask[i, :n] = True
            adjacency[i, :n, :n] = e.adjacency
            spd[i, :n, :n] = e.spd
            descriptors[i, :n] = standardise_descriptors(e.descriptors)
        return cls(
            names=tuple(e.name for e in embodiments),
            joint_mask=torch.from_numpy(joint_mask),
            adjacency=torch.from_numpy(adjacency),
            spd=torch.from_numpy(spd),
            descriptors=torch.from_numpy(descriptors),
        )

    @property
    def max_joints(self) -> int:
        return self.joint_mask.shape[1]

    def to(self, device: torch.device | str) -> EmbodimentBatch:
        return EmbodimentBatch(
            self.names, *(t.to(device) for t in (self.joint_mask, self.adjacency, self.spd, self.descriptors))
        )

    def repeat(self, b: int) -> EmbodimentBatch:
        """One embodiment's batch (size 1) repeated to batch size b (a mini-batch holds one embodiment)."""
        if len(self.names) != 1:
            raise ValueError("repeat() expects a batch of one embodiment")
        tensors = (self.joint_mask, self.adjacency, self.spd, self.descriptors)
        return EmbodimentBatch(self.names * b, *(t.expand(b, *t.shape[1:]).contiguous() for t in tensors))
