"""`load_embodiment(name_or_path, action_joints=None) -> Embodiment` and the built-in registry."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from pathlib import Path

from morphformer.embodiment.core import ContactParams, Embodiment, Joint
from morphformer.embodiment.description import (
    MIN_AXIS_LENGTH,
    MOVABLE_TYPES,
    JointSpec,
    RobotDescription,
    check_joint_count,
    check_mimics,
)
from morphformer.embodiment.descriptors import DEFAULT_CONTACT, descriptor_matrix
from morphformer.embodiment.errors import (
    DescriptionNotFoundError,
    InvalidDescriptionError,
    JointLimitError,
    NoMovableJointError,
    UnknownEmbodimentError,
    UnknownJointError,
)
from morphformer.embodiment.frames import AXIS_FRAMES, base_axes
from morphformer.embodiment.graph import adjacency_and_spd, contracted_edges, parent_joints
from morphformer.embodiment.xml import check_numbers, parse_xml
from morphformer.errors import ConfigError

ASSETS = Path(__file__).parent / "assets"
# Built-in embodiments: our own URDFs (sources in each folder's SOURCES.md).
BUILTIN_EMBODIMENTS: dict[str, Path] = {
    name: ASSETS / name / "robot.urdf" for name in ("panda", "so101", "g1_dex1", "ur5e", "iiwa")
}


def load_embodiment(
    name_or_path: str | Path, action_joints: list[str] | None = None, axis_frame: str = "joint"
) -> Embodiment:
    """A built-in name (`BUILTIN_EMBODIMENTS`) or a `.urdf` / MJCF `.xml` path -> Embodiment.

    action_joints: the joints the action vector drives, in action order; default: URDF movable
    non-mimic joints in file order, MJCF actuator-driven joints in actuator order.
    axis_frame: the frame of the descriptors' axis columns: "joint" (as written, the paper's) or
    "base" (the robot's base frame at the zero configuration; see `frames.py`).
    """
    if axis_frame not in AXIS_FRAMES:
        raise ConfigError(f"axis_frame {axis_frame!r}: choose 'joint' (the paper's) or 'base'")
    path, name = _resolve(name_or_path)
    root = parse_xml(path)
    if root.tag == "robot":
        from morphformer.embodiment.urdf import read_urdf

        description = read_urdf(root, path)
    elif root.tag == "mujoco":
        from morphformer.embodiment.mjcf import read_mjcf

        check_joint_count(len(root.findall(".//body")), str(path))  # before MuJoCo compiles it: a body is >= 1 joint

        description = read_mjcf(path)
    else:
        raise InvalidDescriptionError(f"{path}: root element <{root.tag}> is neither URDF <robot> nor MJCF <mujoco>")
    embodiment = build_embodiment(description, action_joints, name or description.name, path, axis_frame)
    check_numbers(root, path)  # the attributes no reader checked (the readers' own messages come first)
    return embodiment


def _resolve(name_or_path: str | Path) -> tuple[Path, str | None]:
    if isinstance(name_or_path, str) and name_or_path in BUILTIN_EMBODIMENTS:
        return BUILTIN_EMBODIMENTS[name_or_path], name_or_path
    path = Path(name_or_path)
    if path.is_file():
        return path, None
    if path.suffix or "/" in str(name_or_path):
        raise DescriptionNotFoundError(f"{path}: no such file; give a .urdf / MJCF .xml path or a built-in name")
    raise UnknownEmbodimentError(
        f"unknown embodiment {str(name_or_path)!r}: not a file and not a built-in ({', '.join(BUILTIN_EMBODIMENTS)})"
    )


def build_embodiment(
    description: RobotDescription, action_joints: list[str] | None, name: str, source: Path, axis_frame: str = "joint"
) -> Embodiment:
    where = str(source)
    check_joint_count(len(description.joints), where)
    check_mimics(description.joints, where)
    by_name = {j.name: j for j in description.joints}
    movable = [j.name for j in description.joints if j.type in MOVABLE_TYPES and j.mimic is None]
    if not movable:
        raise NoMovableJointError(
            f"{where}: no movable joint (revolute, continuous or prismatic, not a mimic, or MJCF hinge/slide); "
            "an embodiment needs at least one action joint"
        )
    selected = list(description.default_action_joints if action_joints is None else action_joints)
    if not selected:
        raise NoMovableJointError(f"{where}: no action joints (MJCF: no actuator drives a joint); pass action_joints")
    _check_selection(selected, by_name, movable, where)
    joints = tuple(_action_joint(by_name[n], description, where) for n in selected)
    edges, root_groups = contracted_edges(description.joints, selected, where)
    axes = base_axes(description.joints, selected, parent_joints(description.joints, where))
    joints = tuple(dataclasses.replace(j, axis_base=axes[j.name]) for j in joints)
    adjacency, spd = adjacency_and_spd(len(selected), edges, root_groups)
    return Embodiment(
        name=name,
        joints=joints,
        adjacency=adjacency,
        spd=spd,
        descriptors=descriptor_matrix(joints, axis_frame),
        source=source,
        cameras=description.cameras,
        axis_frame=axis_frame,
    )


def _check_selection(selected: list[str], by_name: dict[str, JointSpec], movable: list[str], where: str) -> None:
    duplicates = sorted(n for n, count in Counter(selected).items() if count > 1)
    if duplicates:
        raise UnknownJointError(f"{where}: action joints listed twice: {', '.join(duplicates)}")
    for n in selected:
        j = by_name.get(n)
        if j is None:
            raise UnknownJointError(f"{where}: no joint named {n!r}; movable joints are: {', '.join(movable)}")
        if j.mimic is not None:
            raise UnknownJointError(f"{where}: joint {n!r} mimics {j.mimic!r}; drive {j.mimic!r} instead")
        if j.type not in MOVABLE_TYPES:
            raise UnknownJointError(
                f"{where}: joint {n!r} is {j.type}, not a one-DoF joint; movable joints are: {', '.join(movable)}"
            )


def _action_joint(spec: JointSpec, description: RobotDescription, where: str) -> Joint:
    if spec.type == "continuous":
        lower, upper = -math.pi, math.pi
    elif spec.lower is None or spec.upper is None:
        raise JointLimitError(
            f"{where}: {spec.type} joint {spec.name!r} has no limits; add <limit lower=... upper=...> (MJCF: range=...)"
        )
    else:
        lower, upper = spec.lower, spec.upper
    if not (math.isfinite(lower) and math.isfinite(upper)):
        raise JointLimitError(
            f"{where}: joint {spec.name!r} has a non-finite limit [{lower}, {upper}]; give finite lower/upper"
        )
    if lower > upper:
        raise JointLimitError(f"{where}: joint {spec.name!r} has lower {lower} > upper {upper}; swap them")
    contact = description.contacts.get(spec.child) or description.robot_contact or DEFAULT_CONTACT
    _check_contact(contact, spec.name, where)
    if not all(math.isfinite(a) for a in spec.axis) or math.hypot(*spec.axis) < MIN_AXIS_LENGTH:
        raise InvalidDescriptionError(
            f"{where}: joint {spec.name!r} has axis {spec.axis}, not a direction; give a finite unit vector"
        )
    norm = math.hypot(*spec.axis)  # no underflow for tiny components (sqrt of squares gave 0 for 1e-320)
    return Joint(
        name=spec.name,
        type=spec.type,
        axis=tuple(a / norm for a in spec.axis),
        lower=lower,
        upper=upper,  # type: ignore[arg-type]
        parent_link=spec.parent,
        child_link=spec.child,
        contact=contact,
    )


def _check_contact(contact: ContactParams, joint: str, where: str) -> None:
    values = (
        contact.lateral_friction,
        contact.spinning_friction,
        contact.rolling_friction,
        contact.stiffness,
        contact.damping,
    )
    if not all(math.isfinite(v) for v in values) or contact.stiffness <= 0 or contact.damping <= 0:
        raise InvalidDescriptionError(
            f"{where}: contact values of joint {joint!r} ({contact.source}) must be finite with stiffness, damping > 0; got {values}"
        )
    frictions = {
        "lateral_friction": contact.lateral_friction,
        "spinning_friction": contact.spinning_friction,
        "rolling_friction": contact.rolling_friction,
    }
    negative = [f"{name} {value:g}" for name, value in frictions.items() if value < 0]
    if negative:
        raise InvalidDescriptionError(
            f"{where}: contact of joint {joint!r} ({contact.source}) has negative {', '.join(negative)}; "
            "friction coefficients are >= 0 (fix the <contact> values)"
        )
