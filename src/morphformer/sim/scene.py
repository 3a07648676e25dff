"""Scene assembly with `mujoco.MjSpec`: the embodiment's own URDF on a table, plus a task layout.

MuJoCo's URDF import keeps collision geometry only (visuals are discarded, so rendering stays
low-poly), ignores `<contact>` tags and adds no actuators. `robot_spec` therefore resolves
`package://` paths and keeps fixed links as bodies; `build_scene` adds gravity compensation,
one position actuator per action joint (the URDF's mimic fingers follow through the equality
constraints the import creates), geom friction from the parsed `<contact>` values, a TCP site per
arm, the cameras, a light without shadows, the table, the objects and the containers.
"""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from morphformer.embodiment.core import ContactParams, Embodiment
from morphformer.errors import SimError
from morphformer.sim.robots import RobotRig
from morphformer.sim.tasks import ContainerKind, Layout, ObjectKind, Placed, Task

TIMESTEP = 0.004  # s; 25 physics steps per 10 Hz control step
TABLE_HALF_WIDTH, TABLE_THICKNESS = 0.8, 0.04  # m; the table top is z = 0
OBJECT_FRICTION = (0.005, 0.002)  # torsional (m), rolling (m): round things settle
ROUND_WALL_SEGMENTS = 10

_GEOM = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
}


def _resolve_paths(urdf_text: str, urdf_dir: Path) -> str:
    """`package://pkg/rest` and relative mesh filenames -> absolute paths that exist."""

    def resolve(match: re.Match) -> str:
        ref = match.group(1)
        if ref.startswith("package://"):
            pkg, _, rest = ref[len("package://") :].partition("/")
            candidates = [urdf_dir / rest, urdf_dir / pkg / rest, urdf_dir.parent / pkg / rest]
        else:
            candidates = [Path(ref) if Path(ref).is_absolute() else urdf_dir / ref]
        for path in candidates:
            if path.is_file():
                return f'filename="{path.resolve()}"'
        raise SimError(f"{urdf_dir}: mesh {ref!r} not found (looked in {', '.join(map(str, candidates))})")

    return re.sub(r'filename="([^"]+)"', resolve, urdf_text)


def robot_spec(embodiment: Embodiment) -> mujoco.MjSpec:
    """The embodiment's URDF as an `MjSpec` (collision geometry, fixed links kept as bodies)."""
    if embodiment.source is None or Path(embodiment.source).suffix.lower() != ".urdf":
        raise SimError(f"embodiment {embodiment.name!r}: the simulator needs a URDF source, got {embodiment.source}")
    path = Path(embodiment.source)
    spec = mujoco.MjSpec.from_string(_resolve_paths(path.read_text(), path.parent))
    spec.compiler.fusestatic = False  # the TCP and camera hang from fixed links (e.g. panda_hand)
    return spec


def look_at_quat(pos: np.ndarray, target: np.ndarray, up: ArrayLike = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Quaternion (w, x, y, z) of a MuJoCo camera at `pos` looking at `target` (camera looks
    along its -z axis with +y up)."""
    forward = np.asarray(target, float) - np.asarray(pos, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-6:  # looking along `up`: any perpendicular will do
        right = np.cross(forward, [1.0, 0.0, 0.0] if abs(forward[0]) < 0.9 else [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    cam_up = np.cross(right, forward)
    rot = np.stack([right, cam_up, -forward], axis=1)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.flatten())
    return quat


def _yaw_quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def _link_contacts(spec: mujoco.MjSpec, embodiment: Embodiment) -> dict[str, ContactParams]:
    """Contact values per link: its action joint's; a mimic link takes its leader's; any other link
    its nearest ancestor's; links above every action joint the first action joint's."""
    by_link = {j.child_link: j.contact for j in embodiment.joints}
    by_joint = {j.name: j.contact for j in embodiment.joints}
    for eq in spec.equalities:  # URDF mimic -> joint equality (follower name1, leader name2)
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and eq.name2 in by_joint:
            follower = spec.joint(eq.name1)
            if follower is not None:
                by_link.setdefault(follower.parent.name, by_joint[eq.name2])
    fallback = embodiment.joints[0].contact
    contacts: dict[str, ContactParams] = {}

    def visit(body: mujoco.MjsBody, inherited: ContactParams) -> None:
        own = by_link.get(body.name, inherited)
        contacts[body.name] = own
        for child in body.bodies:
            visit(child, own)

    for root in spec.worldbody.bodies:
        visit(root, fallback)
    return contacts


def _add_robot(spec: mujoco.MjSpec, embodiment: Embodiment, rig: RobotRig) -> str:
    """Mount, actuate and colour the robot already in `spec`; returns the root body's name."""
    roots = list(spec.worldbody.bodies)
    if len(roots) != 1:
        raise SimError(f"{embodiment.source}: expected one root link, found {[b.name for b in roots]}")
    root = roots[0]
    root.pos = list(rig.base_pos)
    contacts = _link_contacts(spec, embodiment)
    gripper_joints = {arm.gripper for arm in rig.arms}
    for body in root.find_all(mujoco.mjtObj.mjOBJ_BODY) + [root]:
        body.gravcomp = 1.0  # position control then tracks without steady-state sag
        contact = contacts[body.name]
        for geom in body.geoms:
            geom.friction = [contact.lateral_friction, contact.spinning_friction, contact.rolling_friction]
            geom.condim = 4  # sliding + torsional friction: grasps resist twisting
            geom.rgba = list(rig.rgba)
            if not rig.self_collision:  # type 2 / affinity 1 meets the scene's 1 / 1, never another robot geom
                geom.contype, geom.conaffinity = 2, 1
    for joint in spec.joints:
        joint.armature = rig.armature
    for joint in embodiment.joints:
        if spec.joint(joint.name) is None:
            raise SimError(f"{embodiment.source}: action joint {joint.name!r} is not in the MuJoCo model")
        actuator = spec.add_actuator(name=joint.name, target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=rig.kp.get(joint.name, rig.default_kp), dampratio=rig.dampratio)
        actuator.ctrlrange = [joint.lower, joint.upper]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        if joint.name in gripper_joints:
            for geom in spec.joint(joint.name).parent.geoms:
                geom.rgba = [0.2, 0.2, 0.22, 1.0]
    for eq in spec.equalities:  # colour mimic fingers like their leader
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and eq.name2 in gripper_joints and spec.joint(eq.name1) is not None:
            for geom in spec.joint(eq.name1).parent.geoms:
                geom.rgba = [0.2, 0.2, 0.22, 1.0]
    for i, arm in enumerate(rig.arms):
        ee = spec.body(arm.ee_link)
        if ee is None:
            raise SimError(f"{embodiment.source}: end-effector link {arm.ee_link!r} is not in the model")
        ee.add_site(name=f"tcp{i}", pos=list(arm.tcp), size=[0.005, 0, 0], group=3)
    ee = spec.body(rig.arms[0].ee_link)
    cam_pos, ahead = (np.asarray(v, float) for v in rig.wrist_camera)
    up = np.cross(rig.arms[0].approach, rig.arms[0].closing)  # image rows across the fingers
    ee.add_camera(name="wrist", pos=list(cam_pos), quat=list(look_at_quat(cam_pos, ahead, up)), fovy=75.0)
    return root.name


def _add_object(spec: mujoco.MjSpec, name: str, placed: Placed) -> None:
    kind: ObjectKind = placed.kind  # type: ignore[assignment]
    z = kind.half_height(placed.scale) + 1e-4
    body = spec.worldbody.add_body(name=name, pos=[placed.xy[0], placed.xy[1], z], quat=_yaw_quat(placed.yaw))
    body.add_freejoint(name=name)
    geom_quat = [np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0] if kind.lying else [1.0, 0.0, 0.0, 0.0]
    body.add_geom(
        name=name,
        type=_GEOM[kind.shape],
        size=[s * placed.scale for s in kind.size] + [0.0] * (3 - len(kind.size)),
        quat=geom_quat,
        rgba=list(placed.rgba),
        mass=kind.mass,
        friction=[kind.friction, *OBJECT_FRICTION],
        condim=6,
    )


def _add_container(spec: mujoco.MjSpec, name: str, placed: Placed) -> None:
    """A static open container: a floor plus box walls (a ring of boxes when round)."""
    kind: ContainerKind = placed.kind  # type: ignore[assignment]
    body = spec.worldbody.add_body(name=name, pos=[placed.xy[0], placed.xy[1], 0.0])
    hx, hy = kind.inner_half_extents(placed.scale)
    t, h, f = kind.wall_thickness, kind.wall_height, kind.floor_thickness
    rgba = list(placed.rgba)
    box = mujoco.mjtGeom.mjGEOM_BOX
    if kind.round:
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[hx + t, f / 2, 0], pos=[0, 0, f / 2], rgba=rgba)
        radius = hx + t / 2
        half_len = radius * np.tan(np.pi / ROUND_WALL_SEGMENTS) + t / 2
        for k in range(ROUND_WALL_SEGMENTS):
            angle = 2 * np.pi * k / ROUND_WALL_SEGMENTS
            body.add_geom(
                type=box,
                size=[t / 2, half_len, h / 2],
                rgba=rgba,
                quat=_yaw_quat(angle),
                pos=[radius * np.cos(angle), radius * np.sin(angle), f + h / 2],
            )
    else:
        body.add_geom(type=box, size=[hx + t, hy + t, f / 2], pos=[0, 0, f / 2], rgba=rgba)
        for sx in (-1, 1):
            body.add_geom(type=box, size=[t / 2, hy + t, h / 2], pos=[sx * (hx + t / 2), 0, f + h / 2], rgba=rgba)
        for sy in (-1, 1):
            body.add_geom(type=box, size=[hx, t / 2, h / 2], pos=[0, sy * (hy + t / 2), f + h / 2], rgba=rgba)


def build_scene(base: mujoco.MjSpec, embodiment: Embodiment, rig: RobotRig, layout: Layout) -> mujoco.MjModel:
    """Compile the robot (a copy of `base`, from `robot_spec`) with a table and `layout`.

    Bodies: `object` (free), `target` (the container), `distractor{i}`, `distractor_container{i}`.
    Cameras: `scene` (fixed), `wrist` (on arms[0]'s end effector). Sites: `tcp{i}` per arm.
    """
    spec = base.copy()
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0  # stiffer friction cone: objects do not creep out of a grasp
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.map.znear = 0.005  # (of the model extent) the wrist camera sits close to the fingers
    root = _add_robot(spec, embodiment, rig)

    world = spec.worldbody
    world.add_light(name="top", pos=[0.3, 0.0, 2.0], dir=[0.0, 0.2, -1.0], castshadow=False, diffuse=[0.5, 0.5, 0.5])
    world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], pos=[0, 0, -0.75], rgba=[0.3, 0.32, 0.35, 1]
    )
    x_lo, x_hi = rig.table_x
    table = world.add_body(name="table", pos=[(x_lo + x_hi) / 2, 0.0, -TABLE_THICKNESS / 2])
    half = [(x_hi - x_lo) / 2, TABLE_HALF_WIDTH, TABLE_THICKNESS / 2]
    table.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=half, rgba=[0.62, 0.5, 0.38, 1])
    spec.add_exclude(bodyname1="table", bodyname2=root)
    cam_pos, cam_target = (np.asarray(v, float) for v in rig.scene_camera)
    world.add_camera(name="scene", pos=list(cam_pos), quat=list(look_at_quat(cam_pos, cam_target)), fovy=55.0)

    _add_object(spec, "object", layout.obj)
    _add_container(spec, "target", layout.container)
    for i, placed in enumerate(layout.distractors):
        _add_object(spec, f"distractor{i}", placed)
    for i, placed in enumerate(layout.distractor_containers):
        _add_container(spec, f"distractor_container{i}", placed)
    return spec.compile()


def target_region(task: Task, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """World AABB (lo, hi) the object's AABB centre must reach (docs/design/sim.md, "Success")."""
    placed = layout.container
    return task.container.region(np.array(placed.xy), placed.scale)
