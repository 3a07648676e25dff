"""A `RobotRig` derived from the description alone, for arms without a hand-written rig (the UR5e,
the iiwa, generated arms): one serial arm whose last action joint is a prismatic finger driving a
mimic finger (a parallel gripper). docs/design/sim.md, "Derived rigs", has the numbers.

- tool-centre point: the centre of the fingers' collision geometry, in the gripper joint's parent
  link (the hand); approach: from the hand's origin towards the TCP; closing: the finger's axis;
- mount: of `MOUNT_XS`, the root link's x that reaches every `REACH_POINTS` with the most joint-limit
  margin to spare;
- home posture: IK for the TCP at `HOME_TCP`, fingers down, from `HOME_STARTS` seeded postures, the
  best fit that keeps every link above the table;
- gains: the joint's effort limit (URDF `effort`) at `FULL_EFFORT_ERROR` rad of error;
- cameras: the Panda's scene camera (the scenes are the Panda's), a wrist camera beside the hand.

`qualify` refuses an arm that cannot do a task: its workspace does not cover the placement regions,
or its expert succeeds on too few sampled scenes.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from morphformer.embodiment.core import Embodiment
from morphformer.embodiment.loader import load_embodiment
from morphformer.errors import SimError
from morphformer.sim.ik import DlsIk
from morphformer.sim.robots import RIGS, Arm, RobotRig
from morphformer.sim.scene import robot_spec
from morphformer.sim.tasks import TASKS

HOME_TCP = np.array([0.45, 0.0, 0.25])  # m, world: above the middle of the table's placement regions
HOME_STARTS = 8  # postures the home IK starts from (zero plus seeded uniform draws)
TABLE_CLEARANCE = 0.03  # m every link origin keeps above the table top at home
FULL_EFFORT_ERROR = 0.2  # rad (m) of position error at which a joint's actuator reaches its effort limit
KP_RANGE = (50.0, 500.0)  # N m/rad, the arm joints' gains are clipped to
GRIPPER_KP = 800.0  # N/m (the Panda's finger gain)
SCENE_CAMERA = RIGS["panda"].scene_camera
MOUNT_XS = (0.0, -0.1, -0.2, -0.3)  # m, world x of the root link the derivation tries
# The placement regions the derived arms' tasks share (the Panda's), at the grasp and the carry height:
# each (x, y, z) must be reached with the fingers down.
REACH_POINTS = tuple(
    (float(x), float(y), z)
    for (x_lo, x_hi), (y_lo, y_hi) in (
        TASKS[("panda", "cube_in_bowl")].obj_region,
        TASKS[("panda", "cube_in_bowl")].container_region,
    )
    for x, y in ((x_lo, y_lo), (x_lo, y_hi), (x_hi, y_lo), (x_hi, y_hi), ((x_lo + x_hi) / 2, (y_lo + y_hi) / 2))
    for z in (0.025, 0.2)
)
REACH_TOLERANCE = 0.01  # m of IK error beyond which a workspace point counts as unreachable
MIN_EXPERT_SUCCESS = 0.9  # of sampled scenes, below which `qualify` refuses the arm

_RIG_CACHE: dict[tuple[str, str], RobotRig] = {}


def rig_for(embodiment: str | Embodiment) -> RobotRig:
    """The hand-written rig of a built-in robot (`robots.RIGS`), else the rig derived from its description."""
    name = embodiment if isinstance(embodiment, str) else embodiment.name
    if name in RIGS:
        return RIGS[name]
    embodiment = load_embodiment(embodiment) if isinstance(embodiment, str) else embodiment
    key = (embodiment.name, str(embodiment.source))
    if key not in _RIG_CACHE:
        _RIG_CACHE[key] = derive_rig(embodiment)
    return _RIG_CACHE[key]


def action_noise(embodiment: str) -> float:
    """The rig's DART noise (rad), without deriving a rig: a derived rig keeps `RobotRig`'s default.
    Planning a study of many generated arms needs it per arm, and a derivation takes seconds."""
    return RIGS[embodiment].action_noise if embodiment in RIGS else RobotRig.action_noise


def _gripper(embodiment: Embodiment, model: mujoco.MjModel) -> tuple[str, list[int]]:
    """(driving joint, finger body ids) of the parallel gripper: the last action joint, prismatic,
    with at least one mimic follower."""
    joint = embodiment.joints[-1]
    followers = [
        model.jnt_bodyid[model.eq_obj1id[e]]
        for e in range(model.neq)
        if model.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT and model.joint(int(model.eq_obj2id[e])).name == joint.name
    ]
    if joint.type != "prismatic" or not followers:
        raise SimError(
            f"{embodiment.source}: no parallel gripper to derive a rig from (the last action joint {joint.name!r} "
            "must be a prismatic finger with a <mimic> follower)"
        )
    return joint.name, [model.body(joint.child_link).id, *followers]


def _hand_frame(model: mujoco.MjModel, ee: int, fingers: list[int], gripper: str) -> tuple[np.ndarray, ...]:
    """(tcp, approach, closing) in the hand link's frame, at the zero posture."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    geoms = [
        g
        for body in fingers
        for g in range(model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body])
    ]
    if not geoms:
        raise SimError(f"{model.body(fingers[0]).name}: the fingers have no collision geometry to place the TCP in")
    rot, origin = data.xmat[ee].reshape(3, 3), data.xpos[ee]
    tcp = (rot.T @ (data.geom_xpos[geoms].mean(0) - origin)).round(6)
    if np.linalg.norm(tcp) < 0.01:
        raise SimError(f"{model.body(ee).name}: the fingers sit at the hand's origin; no approach axis to derive")
    approach = tcp / np.linalg.norm(tcp)
    joint = model.joint(gripper).id
    closing = rot.T @ data.xmat[model.jnt_bodyid[joint]].reshape(3, 3) @ model.jnt_axis[joint]
    closing -= (closing @ approach) * approach
    return tcp, approach.round(6), (closing / np.linalg.norm(closing)).round(6)


def derive_rig(embodiment: Embodiment) -> RobotRig:
    """The rig of a serial arm with a parallel gripper (module docstring); raises SimError otherwise."""
    spec = robot_spec(embodiment)
    model = spec.compile()
    gripper, fingers = _gripper(embodiment, model)
    ee_link = embodiment.joints[-1].parent_link
    tcp, approach, closing = _hand_frame(model, model.body(ee_link).id, fingers, gripper)
    finger = embodiment.joints[-1]
    arm = Arm(
        tuple(j.name for j in embodiment.joints[:-1]),
        ee_link,
        tuple(map(float, tcp)),
        tuple(map(float, approach)),
        tuple(map(float, closing)),
        gripper,
        gripper_open=finger.upper,
        gripper_closed=finger.lower,
    )
    efforts = {j.name: float(model.jnt_actfrcrange[model.joint(j.name).id, 1]) for j in embodiment.joints}
    kp = {name: float(np.clip(effort / FULL_EFFORT_ERROR, *KP_RANGE)) for name, effort in efforts.items()}
    kp[gripper] = GRIPPER_KP
    tilts = (0.0,) if len(arm.joints) >= 6 else (0.0, 0.3)  # fewer joints may lean, as the SO-101 does
    mounts = [_mount(spec, arm, x, tilts) for x in MOUNT_XS]
    reached = [m for m in mounts if not m.gaps] or mounts  # an arm that reaches nowhere fully: `qualify` refuses it
    mount = max(reached, key=lambda m: (-len(m.gaps), m.margin))
    side = np.cross(closing, approach)
    return RobotRig(
        base_pos=(mount.x, 0.0, 0.0),
        home=dict(zip(arm.joints, map(float, mount.home), strict=True)),
        arms=(arm,),
        scene_camera=SCENE_CAMERA,
        wrist_camera=(tuple(map(float, 0.06 * side + 0.02 * approach)), tuple(map(float, 0.25 * approach))),
        grasp_yaw=mount.grasp_yaw,
        approach_tilts=tilts,
        self_collision=False,
        kp=kp,
    )


@dataclass(frozen=True)
class Mount:
    """The arm mounted at world x: its home posture, the world yaw of its closing axis there, the
    placement-region points it cannot reach ("(x, y, z): n cm") and its joint-limit margin there (of the
    point nearest a limit: 1 - |q - middle| / half range of its joint nearest a limit)."""

    x: float
    home: np.ndarray
    grasp_yaw: float
    gaps: tuple[str, ...]
    margin: float


def _mount(spec: mujoco.MjSpec, arm: Arm, x: float, tilts: tuple[float, ...]) -> Mount:
    spec = spec.copy()
    next(iter(spec.worldbody.bodies)).pos = [x, 0.0, 0.0]
    spec.body(arm.ee_link).add_site(name="tcp0", pos=list(arm.tcp))
    ik = DlsIk(spec.compile(), arm, "tcp0")
    lower, upper = np.maximum(ik.lower, -np.pi), np.minimum(ik.upper, np.pi)
    middle, half_range = (lower + upper) / 2, (upper - lower) / 2
    home, grasp_yaw = _home(ik, lower, upper)
    gaps, margins = [], []
    for px, py, pz in REACH_POINTS:
        target = np.array([px, py, pz])
        radial = np.array([px - x, py, 0.0]) / max(np.hypot(px - x, py), 1e-6)
        solutions = []
        for tilt in tilts:
            approach = np.sin(tilt) * radial - np.cos(tilt) * np.array([0.0, 0.0, 1.0])
            q = ik.solve(home, target, approach, None, home, iterations=40)
            solutions.append((ik.error(q, target, approach, None), q))
        error, q = min(solutions, key=lambda item: item[0])
        if error > REACH_TOLERANCE:
            gaps.append(f"({px:.2f}, {py:.2f}, {pz:.2f}): {100 * error:.0f} cm")
        margins.append(float(np.min(1 - np.abs(q - middle) / half_range)))
    return Mount(x, home, grasp_yaw, tuple(gaps), float(np.min(margins)))


def _home(ik: DlsIk, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, float]:
    """([A] home posture, world yaw of the closing axis there): the TCP at `HOME_TCP`, fingers down (closing along y),
    the best of `HOME_STARTS` IK solutions that keeps every link above the table."""
    rng = np.random.default_rng(0)
    starts = [np.clip(np.zeros(len(lower)), lower, upper)] + [rng.uniform(lower, upper) for _ in range(HOME_STARTS - 1)]
    middle, half_range = (lower + upper) / 2, (upper - lower) / 2
    down = np.array([0.0, 0.0, -1.0])
    # Six joints or more also turn the hand so that its fingers close along world y (as the Panda's
    # at home): the task's object yaws are centred on that grasp (`Task.obj_yaw`).
    closing = np.array([0.0, 1.0, 0.0]) if len(lower) >= 6 else None
    best, best_score = starts[0], np.inf
    for start in starts:
        q = ik.solve(start, HOME_TCP, down, closing, middle, iterations=100)
        score = ik.error(q, HOME_TCP, down, closing)
        if ik.data.xpos[2:, 2].min() < TABLE_CLEARANCE:  # (bodies 0, 1: the world, the root link)
            score += 1.0  # a link in the table
        score += 0.01 * float(
            np.mean(((q - middle) / half_range) ** 2)
        )  # of equal fits the one farthest from its limits
        if score < best_score:
            best, best_score = q, score
    ik.error(best, HOME_TCP, down, closing)
    frame = ik.data.site_xmat[ik.site].reshape(3, 3) @ ik.local
    return best, float(np.arctan2(frame[1, 1], frame[0, 1]))


def workspace_gaps(embodiment: Embodiment) -> tuple[str, ...]:
    """The `REACH_POINTS` the arm, as its rig mounts it, cannot reach with the fingers down ("(x, y, z): n cm")."""
    rig = rig_for(embodiment)
    return _mount(robot_spec(embodiment), rig.arms[0], rig.base_pos[0], rig.approach_tilts).gaps


def qualify(embodiment: Embodiment, task: str, seeds) -> dict:
    """Whether the arm can do `task`: its workspace covers the placement regions (`REACH_POINTS`) and
    its expert succeeds on at least `MIN_EXPERT_SUCCESS` of `seeds`. Returns {"accepted", "reason",
    "base_x", "workspace_gaps", "expert": measure_expert's result or None}."""
    from morphformer.sim.expert import measure_expert

    gaps = workspace_gaps(embodiment)
    verdict = {
        "accepted": False,
        "base_x": rig_for(embodiment).base_pos[0],
        "workspace_gaps": list(gaps),
        "expert": None,
    }
    if gaps:
        return verdict | {
            "reason": f"its workspace does not cover the table: {len(gaps)} of {len(REACH_POINTS)} points out of reach, e.g. {gaps[0]}"
        }
    result = measure_expert(embodiment, task, seeds)
    accepted = result["success_rate"] >= MIN_EXPERT_SUCCESS
    reason = (
        f"its expert succeeds on {result['successes']}/{result['episodes']} sampled scenes (< {MIN_EXPERT_SUCCESS:.0%})"
    )
    return verdict | {"accepted": accepted, "reason": "" if accepted else reason, "expert": result}
