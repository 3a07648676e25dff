"""Generated serial arms with a parallel gripper: `generate_arm(seed, dof=None) -> GeneratedArm`,
its URDF text deterministic per (seed, dof) (docs/design/embodiment.md, "Generated arms").

At the zero posture the arm stands straight up: every joint sits on its parent link's z axis at
the offset its segment draws, yaws and rolls turn about z, pitches about y (x for the second wrist
pitch of the UR-like family). After the last joint a flange and a parallel gripper (a hand, a
prismatic finger and its mimic) point along z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from morphformer.errors import ConfigError

GENERATED_PREFIX = "generated"  # robot names "generated_s{seed}_d{dof}"; the simulator's tasks key on it
DOF_RANGE = (4, 7)  # arm joints, the gripper not counted

# family -> joints as "axis:segment". Axes: Y (base yaw) and R (roll) turn about the link (z), P
# pitches about y, X about x. Segments: the offset of the joint from the previous one along the
# previous link; "-" is none, a segment named twice is split at a drawn fraction between the two joints.
FAMILIES: dict[int, dict[str, str]] = {
    4: {"YPPP": "Y:base P:- P:upper P:fore"},  # desktop palletising arms
    5: {
        "YPPPR": "Y:base P:- P:upper P:fore R:wrist",  # SO-100/101, WidowX
        "YPPRP": "Y:base P:- P:upper R:fore P:fore",  # a forearm roll, then the wrist pitch
    },
    6: {
        "YPPRPR": "Y:base P:- P:upper R:fore P:fore R:wrist",  # spherical wrist (PUMA, ABB, KUKA KR)
        "YPPPXR": "Y:base P:- P:upper P:fore X:wrist R:wrist",  # UR-like three-axis wrist
    },
    7: {
        "YPRPRPR": "Y:base P:- R:upper P:upper R:fore P:fore R:wrist",  # iiwa, Panda, Gen3
        "YPPRPXR": "Y:base P:- P:upper R:fore P:fore X:wrist R:wrist",  # a redundant UR-like wrist
    },
}
AXES = {"Y": (0, 0, 1), "R": (0, 0, 1), "P": (0, 1, 0), "X": (1, 0, 0)}


@dataclass(frozen=True)
class ArmRanges:
    """Uniform ranges (lo, hi) the generator draws from (metres, kg, rad, N m, N)."""

    base: tuple[float, float] = (0.10, 0.35)  # shoulder height above the mount
    upper: tuple[float, float] = (0.30, 0.55)  # shoulder to elbow
    fore: tuple[float, float] = (0.25, 0.50)  # elbow to wrist
    wrist: tuple[float, float] = (0.04, 0.12)  # between the wrist joints
    flange: tuple[float, float] = (0.02, 0.08)  # last joint to the gripper's hand
    split: tuple[float, float] = (0.3, 0.7)  # fraction of a shared segment before its first joint
    radius: tuple[float, float] = (0.045, 0.06)  # first link's radius
    taper: tuple[float, float] = (0.85, 0.93)  # each link's radius / its parent's
    density: tuple[float, float] = (4.0, 10.0)  # kg per metre of link
    motor: tuple[float, float] = (0.3, 1.2)  # kg of each joint's housing
    yaw_roll_limit: tuple[float, float] = (2.6, 3.1)  # +- rad
    pitch_limit: tuple[float, float] = (1.9, 2.6)  # +- rad
    velocity: tuple[float, float] = (1.5, 3.2)  # rad/s
    proximal_effort: tuple[float, float] = (80.0, 200.0)  # N m, the first three joints
    distal_effort: tuple[float, float] = (15.0, 45.0)  # N m, the others
    gripper_scale: tuple[float, float] = (0.9, 1.1)  # of the hand's and fingers' sizes
    stroke: tuple[float, float] = (0.035, 0.045)  # m per finger
    gripper_effort: tuple[float, float] = (40.0, 120.0)  # N
    finger_friction: tuple[float, float] = (0.9, 1.3)  # lateral; the body's is (0.4, 0.8)
    body_friction: tuple[float, float] = (0.4, 0.8)
    spinning_friction: tuple[float, float] = (0.02, 0.08)
    contact_stiffness: tuple[float, float] = (1e4, 4e4)
    contact_damping: tuple[float, float] = (300.0, 1500.0)


RANGES = ArmRanges()


@dataclass(frozen=True)
class GeneratedArm:
    name: str
    family: str
    dof: int
    offsets: tuple[float, ...]  # [dof + 1] m: each joint's offset from the previous one (the first: from
    # the mount), then the flange's from the last joint
    urdf: str

    @property
    def reach(self) -> float:
        """m from the first joint to the flange, stretched (the shoulder height not counted)."""
        return float(sum(self.offsets[1:]))


def _f(value: float) -> str:
    return f"{value:.4f}".rstrip("0").rstrip(".") if value else "0"


def _xyz(v) -> str:
    return " ".join(_f(float(c)) for c in v)


def _inertial(mass: float, radius: float, length: float, z: float) -> str:
    """A solid cylinder of `mass` along z centred at `z` (length 0: a sphere of `radius`)."""
    side = mass * (3 * radius**2 + length**2) / 12 if length else 0.4 * mass * radius**2
    axial = mass * radius**2 / 2 if length else side
    return (
        f'<inertial><origin xyz="0 0 {_f(z)}"/><mass value="{_f(mass)}"/>'
        f'<inertia ixx="{side:.6g}" ixy="0" ixz="0" iyy="{side:.6g}" iyz="0" izz="{axial:.6g}"/></inertial>'
    )


def _contact(lateral: float, spinning: float, stiffness: float, damping: float) -> str:
    return (
        f'<contact><lateral_friction value="{_f(lateral)}"/><spinning_friction value="{_f(spinning)}"/>'
        f'<stiffness value="{_f(stiffness)}"/><damping value="{_f(damping)}"/></contact>'
    )


def _link(name: str, geoms: list[str], inertial: str, contact: str = "") -> str:
    collisions = "".join(f"<collision>{g}</collision><visual>{g}</visual>" for g in geoms)
    return f'  <link name="{name}">{contact}{inertial}{collisions}</link>\n'


def _joint(name: str, kind: str, parent: str, child: str, z: float, extra: str = "") -> str:
    return (
        f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 {_f(z)}"/>{extra}</joint>\n'
    )


def _offsets(segments: list[str], rng: np.random.Generator) -> list[float]:
    """[dof + 1] joint offsets from the previous joint (the last: the flange), shared segments split."""
    lengths = {name: float(rng.uniform(*getattr(RANGES, name))) for name in dict.fromkeys(segments) if name != "-"}
    offsets, seen = [], set()
    for name in segments:
        if name == "-":
            offsets.append(0.0)
        elif segments.count(name) == 1:
            offsets.append(lengths[name])
        elif name not in seen:
            seen.add(name)
            fraction = float(rng.uniform(*RANGES.split))
            offsets.append(lengths[name] * fraction)
            lengths[name] *= 1 - fraction
        else:
            offsets.append(lengths[name])
    return [*offsets, float(rng.uniform(*RANGES.flange))]


def generate_arm(seed: int, dof: int | None = None) -> GeneratedArm:
    """The arm of `seed`: dof drawn from DOF_RANGE unless given (the same arm either way for the drawn
    dof), then the family, segment lengths, radii, masses, limits, efforts and contact values."""
    if seed < 0:
        raise ConfigError(f"--seed {seed}: give a seed >= 0")
    rng = np.random.default_rng(seed)
    drawn = int(rng.integers(DOF_RANGE[0], DOF_RANGE[1] + 1))
    dof = drawn if dof is None else dof
    if not DOF_RANGE[0] <= dof <= DOF_RANGE[1]:
        raise ConfigError(f"--dof {dof}: generated arms have {DOF_RANGE[0]}-{DOF_RANGE[1]} joints")
    families = FAMILIES[dof]
    family = sorted(families)[int(rng.integers(len(families)))]
    joints = [item.split(":") for item in families[family].split()]
    offsets = _offsets([segment for _, segment in joints], rng)
    name = f"{GENERATED_PREFIX}_s{seed}_d{dof}"
    r = RANGES
    body_contact = _contact(
        rng.uniform(*r.body_friction),
        rng.uniform(*r.spinning_friction),
        rng.uniform(*r.contact_stiffness),
        rng.uniform(*r.contact_damping),
    )
    radius = float(rng.uniform(*r.radius))
    taper = float(rng.uniform(*r.taper))
    density = float(rng.uniform(*r.density))
    parts = [
        f'<?xml version="1.0"?>\n<!-- generated arm: seed {seed}, {dof} DoF, family {family} (morphformer embodiment generate) -->\n'
    ]
    parts.append(f'<robot name="{name}">\n')
    base = f'<origin xyz="0 0 {_f(offsets[0] / 2)}"/><geometry><cylinder radius="{_f(radius * 1.2)}" length="{_f(offsets[0])}"/></geometry>'
    parts.append(_link("link0", [base], _inertial(4.0, radius * 1.2, offsets[0], offsets[0] / 2), body_contact))
    for i, (axis, _) in enumerate(joints):
        link_radius = radius * taper ** (i + 1)
        length = offsets[i + 1]  # this link reaches the next joint (or the flange)
        geoms = [f'<geometry><sphere radius="{_f(link_radius)}"/></geometry>']
        if length > 0.02:
            geoms.append(
                f'<origin xyz="0 0 {_f(length / 2)}"/>'
                f'<geometry><cylinder radius="{_f(0.8 * link_radius)}" length="{_f(length)}"/></geometry>'
            )
        mass = float(rng.uniform(*r.motor)) + density * length
        limit = r.yaw_roll_limit if axis in "YR" else r.pitch_limit
        bound = float(rng.uniform(*limit))
        effort = float(rng.uniform(*(r.proximal_effort if i < 3 else r.distal_effort)))
        velocity = float(rng.uniform(*r.velocity))
        extra = (
            f'<axis xyz="{_xyz(AXES[axis])}"/>'
            f'<limit lower="{_f(-bound)}" upper="{_f(bound)}" effort="{_f(effort)}" velocity="{_f(velocity)}"/>'
        )
        parts.append(_joint(f"joint{i + 1}", "revolute", f"link{i}", f"link{i + 1}", offsets[i], extra))
        parts.append(_link(f"link{i + 1}", geoms, _inertial(mass, link_radius, length, length / 2)))
    parts.append(_gripper(f"link{dof}", offsets[-1], rng))
    parts.append("</robot>\n")
    return GeneratedArm(name, family, dof, tuple(offsets), "".join(parts))


def _gripper(parent: str, flange: float, rng: np.random.Generator) -> str:
    """The hand (a box), a prismatic finger along y and its mimic along -y, pads 5 cm long."""
    r = RANGES
    s = float(rng.uniform(*r.gripper_scale))
    stroke = float(rng.uniform(*r.stroke))
    effort = float(rng.uniform(*r.gripper_effort))
    finger_contact = _contact(
        rng.uniform(*r.finger_friction),
        rng.uniform(*r.spinning_friction),
        rng.uniform(*r.contact_stiffness),
        rng.uniform(*r.contact_damping),
    )
    hand_h, finger_at = 0.08 * s, 0.08 * s
    hand = (
        f'<origin xyz="0 0 {_f(hand_h / 2)}"/><geometry><box size="{_xyz((0.05 * s, 0.15 * s, hand_h))}"/></geometry>'
    )
    parts = [
        _joint("gripper_hand_joint", "fixed", parent, "gripper_hand", flange),
        _link("gripper_hand", [hand], _inertial(0.8 * s, 0.05 * s, hand_h, hand_h / 2)),
    ]
    limit = f'<limit lower="0" upper="{_f(stroke)}" effort="{_f(effort)}" velocity="0.15"/>'
    for side, sign, mimic in (
        ("left", 1, ""),
        ("right", -1, '<mimic joint="gripper_finger_joint" multiplier="1" offset="0"/>'),
    ):
        pad = f'<origin xyz="0 {_f(sign * 0.007)} 0.025"/><geometry><box size="0.022 0.014 0.05"/></geometry>'
        joint = "gripper_finger_joint" if not mimic else "gripper_finger_mimic_joint"
        extra = f'<axis xyz="0 {sign} 0"/>{limit}{mimic}'
        parts.append(_joint(joint, "prismatic", "gripper_hand", f"gripper_{side}finger", finger_at, extra))
        parts.append(_link(f"gripper_{side}finger", [pad], _inertial(0.05, 0.01, 0.05, 0.025), finger_contact))
    return "".join(parts)


# The fixed arm lists (issue 31's transfer study): every seed in 0-47 that `morphformer sim qualify`
# accepted (workspace over the table, expert on >= 90 % of 20 scenes of can_in_mug; the 9 refused,
# 0, 12, 15, 16, 18, 19, 23, 25 and 39, all fell short of the table's far corner). Every third
# accepted seed is held out; results/generated_arms/arms.json records each arm's verdict.
TRAINING_ARMS: tuple[int, ...] = (
    1,
    2,
    4,
    5,
    7,
    8,
    10,
    11,
    14,
    17,
    21,
    22,
    26,
    27,
    29,
    30,
    32,
    33,
    35,
    36,
    38,
    40,
    42,
    43,
    45,
    46,
)
HELD_OUT_ARMS: tuple[int, ...] = (3, 6, 9, 13, 20, 24, 28, 31, 34, 37, 41, 44, 47)
