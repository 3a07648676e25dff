"""MJCF -> RobotDescription through MuJoCo's own compiler (`MjSpec`), so defaults/classes resolve.

Mapping (docs/design/embodiment.md): hinge -> revolute (continuous when not limited), slide ->
prismatic, free -> floating, ball -> ball. A body with several joints chains them through
intermediate links; a body with none is welded (a fixed joint). Contact values of a joint come
from the first geom of its body: friction (slide, torsion, roll) -> lateral/spinning/rolling
friction; solref -> stiffness/damping (`solref_to_stiffness_damping`); friction_anchor = 0
(MuJoCo has no such option). Default action joints: the joints driven by actuators, in actuator
order (a tendon actuator drives its first joint); joint equality constraints are mimics.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from morphformer.embodiment.core import ContactParams
from morphformer.embodiment.description import JointSpec, RobotDescription
from morphformer.embodiment.errors import InvalidDescriptionError


def solref_to_stiffness_damping(solref: np.ndarray, solimp: np.ndarray) -> tuple[float, float]:
    """MuJoCo's contact spring: negative solref is (-stiffness, -damping) directly; positive is
    (timeconst, dampratio) with stiffness = 1 / (dmax * timeconst * dampratio)^2 and
    damping = 2 / (dmax * timeconst), dmax = solimp[1] (MuJoCo docs, "Solver parameters")."""
    if solref[0] < 0:
        return float(-solref[0]), float(-solref[1])
    timeconst, dampratio, dmax = float(solref[0]), float(solref[1]), float(solimp[1])
    return 1.0 / (dmax * timeconst * dampratio) ** 2, 2.0 / (dmax * timeconst)


def _geom_contact(model: mujoco.MjModel, geom: int, source: str) -> ContactParams:
    stiffness, damping = solref_to_stiffness_damping(model.geom_solref[geom], model.geom_solimp[geom])
    slide, torsion, roll = (float(x) for x in model.geom_friction[geom])
    return ContactParams(slide, torsion, roll, stiffness, damping, friction_anchor=False, source=source)


def _name(model: mujoco.MjModel, kind: mujoco.mjtObj, index: int, prefix: str) -> str:
    return mujoco.mj_id2name(model, kind, index) or f"{prefix}{index}"


def _actuated_joints(model: mujoco.MjModel) -> list[int]:
    """Joint ids driven by actuators, in actuator order, each once."""
    driven: list[int] = []
    for a in range(model.nu):
        trn = int(model.actuator_trntype[a])  # numpy ints do not compare equal to the enums inside `in`
        if trn in (mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_JOINTINPARENT):
            joint = int(model.actuator_trnid[a, 0])
        elif trn == mujoco.mjtTrn.mjTRN_TENDON:
            t = int(model.actuator_trnid[a, 0])
            adr, num = model.tendon_adr[t], model.tendon_num[t]
            wraps = [w for w in range(adr, adr + num) if int(model.wrap_type[w]) == mujoco.mjtWrap.mjWRAP_JOINT]
            if not wraps:
                continue
            joint = int(model.wrap_objid[wraps[0]])
        else:
            continue
        if joint not in driven:
            driven.append(joint)
    return driven


def read_mjcf(path: Path) -> RobotDescription:
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        model = spec.compile()
    except Exception as err:  # MuJoCo raises ValueError with its compiler message
        raise InvalidDescriptionError(
            f"{path}: MuJoCo cannot compile this MJCF: {str(err).strip().splitlines()[0]}"
        ) from None
    body_name = [_name(model, mujoco.mjtObj.mjOBJ_BODY, b, "body") for b in range(model.nbody)]
    joint_name = [_name(model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in range(model.njnt)]
    mimic = {
        int(model.eq_obj1id[e]): joint_name[int(model.eq_obj2id[e])]
        for e in range(model.neq)
        if int(model.eq_type[e]) == mujoco.mjtEq.mjEQ_JOINT and model.eq_obj2id[e] >= 0
    }
    joints: list[JointSpec] = []
    child_body: dict[str, int] = {}  # child link name -> MuJoCo body id
    identity = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    for b in range(1, model.nbody):
        parent = body_name[model.body_parentid[b]]
        # the body's frame in its parent's (at qpos0); the robot's top body defines the base frame
        rotation = identity if model.body_parentid[b] == 0 else _quat_matrix(model.body_quat[b])
        first, num = model.body_jntadr[b], model.body_jntnum[b]
        if num == 0:
            joints.append(
                JointSpec(
                    f"<weld {body_name[b]}>",
                    "fixed",
                    parent,
                    body_name[b],
                    (0.0, 0.0, 1.0),
                    None,
                    None,
                    rotation=rotation,
                )
            )
        for k, j in enumerate(range(first, first + num)):
            child = body_name[b] if k == num - 1 else f"{body_name[b]}/{joint_name[j]}"
            type_, lower, upper = _joint_type(model, j)
            axis = tuple(float(x) for x in model.jnt_axis[j])
            joints.append(
                JointSpec(
                    joint_name[j],
                    type_,
                    parent,
                    child,
                    axis,
                    lower,
                    upper,
                    mimic.get(j),  # type: ignore[arg-type]
                    rotation=rotation if k == 0 else identity,
                )
            )
            child_body[child] = b
            parent = child
    # every joint of a body (the chained ones too) reads that body's first geom
    contacts = {
        child: _geom_contact(model, int(model.body_geomadr[b]), "mjcf")
        for child, b in child_body.items()
        if model.body_geomnum[b]
    }
    driven = _actuated_joints(model)
    robot_contact = _robot_contact(model, driven)
    return RobotDescription(
        name=spec.modelname if spec.modelname not in ("", "MuJoCo Model") else path.stem,
        joints=tuple(joints),
        default_action_joints=tuple(joint_name[j] for j in driven),
        contacts=contacts,
        robot_contact=robot_contact,
        cameras=tuple(_name(model, mujoco.mjtObj.mjOBJ_CAMERA, c, "camera") for c in range(model.ncam)),
    )


def _quat_matrix(quat: np.ndarray) -> tuple[float, ...]:
    matrix = np.zeros(9)
    mujoco.mju_quat2Mat(matrix, np.asarray(quat, np.float64))
    return tuple(float(x) for x in matrix)


def _joint_type(model: mujoco.MjModel, j: int) -> tuple[str, float | None, float | None]:
    kind = int(model.jnt_type[j])
    limited = bool(model.jnt_limited[j])
    lower, upper = (float(model.jnt_range[j, 0]), float(model.jnt_range[j, 1])) if limited else (None, None)
    if kind == mujoco.mjtJoint.mjJNT_HINGE:
        return ("revolute" if limited else "continuous"), lower, upper
    if kind == mujoco.mjtJoint.mjJNT_SLIDE:
        return "prismatic", lower, upper
    if kind == mujoco.mjtJoint.mjJNT_FREE:
        return "floating", None, None
    return "ball", None, None


def _robot_contact(model: mujoco.MjModel, driven: list[int]) -> ContactParams | None:
    """Robot-wide fallback: the first geom in the subtree (below the world) of the first actuated joint."""
    if not driven:
        return None
    root = int(model.body_rootid[model.jnt_bodyid[driven[0]]])
    for g in range(model.ngeom):
        if model.body_rootid[model.geom_bodyid[g]] == root:
            return _geom_contact(model, g, "robot")
    return None
