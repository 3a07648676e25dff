"""A robot description reduced to what the Embodiment needs: the joint tree and contact values.

Both loaders (URDF, MJCF) produce a `RobotDescription`; graph contraction and descriptors are
computed from it, so the two formats follow exactly the same rules.
"""

from __future__ import annotations

from dataclasses import dataclass

from morphformer.embodiment.core import ContactParams
from morphformer.embodiment.errors import InvalidDescriptionError

MOVABLE_TYPES = ("revolute", "continuous", "prismatic")  # one scalar DoF: may be an action joint
# Joints that connect a body to nothing kinematically (free-floating objects, floating bases).
FLOATING_TYPES = ("floating",)  # MJCF free joints are read as "floating"
# An axis shorter than this is a typo, not a direction (descriptions write unit vectors); normalising
# it would blow rounding noise up into the descriptor, or divide by zero.
MIN_AXIS_LENGTH = 1e-6
# Joints of one description (all types): humanoids with hands have ~70. Above it a description is
# refused before its tree is built (its SPD matrix alone grows as the square).
MAX_JOINTS = 1024


@dataclass(frozen=True)
class JointSpec:
    """One joint of the description, in file order.

    type: URDF names ("revolute", "continuous", "prismatic", "fixed", "floating", "planar");
    MJCF joints map to them (hinge -> revolute/continuous, slide -> prismatic, free -> floating,
    ball -> "ball"). lower/upper: None where the description gives no limit.
    """

    name: str
    type: str
    parent: str  # parent link / body name
    child: str  # child link / body name
    axis: tuple[float, float, float]
    lower: float | None
    upper: float | None
    mimic: str | None = None  # name of the joint this one copies
    # Rotation from the parent link's frame to this joint's frame at the zero configuration, row-major
    # 3x3 (URDF `<origin rpy>`; MJCF: the body's orientation in its parent body for a body's first
    # joint, identity for the others and for bodies directly below the world). Only `axis_frame="base"`
    # descriptors use it (`frames.py`).
    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class RobotDescription:
    """name, joints (file order), default action joints, and contact values per joint's child.

    contacts: child link name -> ContactParams for links with their own contact values.
    robot_contact: the robot-wide fallback (first `<contact>` in the file / first robot geom).
    """

    name: str
    joints: tuple[JointSpec, ...]
    default_action_joints: tuple[str, ...]
    contacts: dict[str, ContactParams]
    robot_contact: ContactParams | None
    cameras: tuple[str, ...] = ()


def check_joint_count(count: int, where: str) -> None:
    if count > MAX_JOINTS:
        raise InvalidDescriptionError(
            f"{where}: {count} joints, more than the {MAX_JOINTS} a description may have; "
            "describe the part of the robot the policy drives"
        )


def check_mimics(joints: tuple[JointSpec, ...], where: str) -> None:
    """Every mimic names a joint of the description that is movable, and following mimics never
    comes back to where it started (a cycle has no joint that drives it)."""
    by_name = {j.name: j for j in joints}
    for j in joints:
        if j.mimic is None:
            continue
        target = by_name.get(j.mimic)
        if target is None:
            raise InvalidDescriptionError(
                f"{where}: joint {j.name!r} mimics {j.mimic!r}, which the description does not have; "
                "fix <mimic joint=...> or remove it"
            )
        if target.type not in MOVABLE_TYPES:
            raise InvalidDescriptionError(
                f"{where}: joint {j.name!r} mimics {j.mimic!r}, a {target.type} joint; a mimic copies a movable joint"
            )
        seen = [j.name]
        while target.mimic is not None and target.name not in seen:
            seen.append(target.name)
            target = by_name[target.mimic]
        if target.name in seen:
            raise InvalidDescriptionError(
                f"{where}: mimic joints form a cycle ({' -> '.join([*seen, target.name])}); one of them must be driven"
            )
