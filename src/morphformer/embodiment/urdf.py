"""URDF -> RobotDescription, including PyBullet's `<contact>` extension inside `<link>`.

yourdfpy's loader parses with lxml's defaults (entity expansion on) and drops `<contact>`, so we
read the few elements we need from our own safe tree (`xml.parse_xml`).
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from pathlib import Path

from lxml import etree

from morphformer.embodiment.core import ContactParams
from morphformer.embodiment.description import (
    MIN_AXIS_LENGTH,
    MOVABLE_TYPES,
    JointSpec,
    RobotDescription,
    check_joint_count,
)
from morphformer.embodiment.descriptors import DEFAULT_CONTACT
from morphformer.embodiment.errors import InvalidDescriptionError
from morphformer.embodiment.frames import rpy_matrix

URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
CONTACT_VALUE_FIELDS = ("lateral_friction", "spinning_friction", "rolling_friction", "stiffness", "damping")


def _float(text: str | None, where: str) -> float:
    try:
        return float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidDescriptionError(f"{where}: {text!r} is not a number") from None


def _floats(text: str, where: str) -> tuple[float, ...]:
    return tuple(_float(t, where) for t in text.split())


def _vector3(text: str, where: str) -> tuple[float, float, float]:
    """Three finite numbers (an axis, an rpy) or InvalidDescriptionError."""
    values = _floats(text, where)
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise InvalidDescriptionError(f"{where}: expected 3 finite numbers, got {text!r}")
    return values  # type: ignore[return-value]


def read_contact(element: etree._Element, where: str) -> ContactParams:
    """`<contact>` -> ContactParams; fields the tag omits take the documented defaults."""
    values = {}
    for field in CONTACT_VALUE_FIELDS:
        child = element.find(field)
        values[field] = (
            getattr(DEFAULT_CONTACT, field) if child is None else _float(child.get("value"), f"{where} <{field}>")
        )
    optional = {}
    for field in ("contact_cfm", "contact_erp"):
        child = element.find(field)
        optional[field] = None if child is None else _float(child.get("value"), f"{where} <{field}>")
    return ContactParams(
        **values, friction_anchor=element.find("friction_anchor") is not None, source="link", **optional
    )


def _read_joint(element: etree._Element, path: Path) -> JointSpec:
    name = element.get("name")
    where = f"{path}: joint {name!r}"
    if not name:
        raise InvalidDescriptionError(f"{path}: a <joint> has no name attribute")
    type_ = element.get("type")
    if type_ not in URDF_JOINT_TYPES:
        raise InvalidDescriptionError(f"{where}: type {type_!r} is not one of {', '.join(URDF_JOINT_TYPES)}")
    links = {}
    for tag in ("parent", "child"):
        ref = element.find(tag)
        if ref is None or not ref.get("link"):
            raise InvalidDescriptionError(f'{where}: missing <{tag} link="..."/>')
        links[tag] = ref.get("link")
    axis_el = element.find("axis")
    axis = (1.0, 0.0, 0.0) if axis_el is None else _vector3(axis_el.get("xyz", "1 0 0"), f"{where} <axis xyz>")
    if type_ in MOVABLE_TYPES and math.hypot(*axis) < MIN_AXIS_LENGTH:
        raise InvalidDescriptionError(
            f"{where}: <axis xyz> {' '.join(f'{a:g}' for a in axis)} has length {math.hypot(*axis):.3g}, "
            f'too short to be a direction (< {MIN_AXIS_LENGTH:g}); give a unit vector such as "0 0 1"'
        )
    origin = element.find("origin")
    rpy = (0.0, 0.0, 0.0) if origin is None else _vector3(origin.get("rpy", "0 0 0"), f"{where} <origin rpy>")
    limit = element.find("limit")
    lower = upper = None
    if limit is not None and type_ in ("revolute", "prismatic"):
        lower = _float(limit.get("lower", "0"), f"{where} <limit lower>")
        upper = _float(limit.get("upper", "0"), f"{where} <limit upper>")
    mimic = element.find("mimic")
    return JointSpec(
        name=name,
        type=type_,
        parent=links["parent"],
        child=links["child"],
        axis=axis,  # type: ignore[arg-type]
        lower=lower,
        upper=upper,
        mimic=None if mimic is None else mimic.get("joint"),
        rotation=rpy_matrix(*rpy),
    )


def read_urdf(root: etree._Element, path: Path) -> RobotDescription:
    """root: the `<robot>` element of a safely parsed URDF."""
    contacts: dict[str, ContactParams] = {}
    robot_contact = None
    for link in root.findall("link"):
        element = link.find("contact")
        if element is None:
            continue
        contact = read_contact(element, f"{path}: link {link.get('name')!r} <contact>")
        contacts[link.get("name")] = contact
        if robot_contact is None:
            robot_contact = dataclasses.replace(contact, source="robot")
    elements = root.findall("joint")
    check_joint_count(len(elements), str(path))  # before any joint is read
    joints = tuple(_read_joint(j, path) for j in elements)
    for kind, names in (
        ("joint", [j.name for j in joints]),
        ("link", [link.get("name") for link in root.findall("link")]),
    ):
        duplicates = sorted(n for n, count in Counter(names).items() if count > 1)
        if duplicates:
            raise InvalidDescriptionError(f"{path}: {kind} names used twice: {', '.join(map(str, duplicates))}")
    declared = {link.get("name") for link in root.findall("link")}
    for j in joints:
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in declared:
                raise InvalidDescriptionError(
                    f"{path}: joint {j.name!r} has {role} link {link!r}, which no <link name=...> declares; "
                    f'add <link name="{link}"/> or fix the joint\'s <{role} link=...>'
                )
    default = tuple(j.name for j in joints if j.type in MOVABLE_TYPES and j.mimic is None)
    return RobotDescription(
        name=root.get("name") or path.stem,
        joints=joints,
        default_action_joints=default,
        contacts=contacts,
        robot_contact=robot_contact,
    )
