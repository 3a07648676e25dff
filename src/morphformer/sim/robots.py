"""How each robot is mounted and driven in simulation (what its URDF does not say).

A `RobotRig` places the robot at the table, gives its home posture, the position-actuator gains,
camera mounts, and for each arm the joints, tool-centre point and gripper the scripted expert uses.
Joint and link names refer to the embodiment's own URDF (`embodiment/assets/<name>/robot.urdf`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Arm:
    """One arm as the expert sees it.

    joints: the arm's IK joints (action joints, excluding the gripper).
    tcp: the tool-centre point (between the fingertips) in `ee_link`'s frame.
    approach: `ee_link`-frame unit axis from the wrist towards the fingertips (points down to grasp).
    closing: `ee_link`-frame unit axis along which the fingers close (aligned with the object's
        narrow side).
    gripper: the gripper's driving joint; `gripper_open`/`gripper_closed` its commanded positions
        (closed lies past the contact point so that the fingers squeeze).
    """

    joints: tuple[str, ...]
    ee_link: str
    tcp: Vec3
    approach: Vec3
    closing: Vec3
    gripper: str
    gripper_open: float
    gripper_closed: float


@dataclass(frozen=True)
class RobotRig:
    """base_pos: world position of the robot's root link (table top at z=0, robot faces +x).
    home: joint -> initial position (joints not named start at 0, clipped to their limits).
    kp: joint -> position gain (N m/rad or N/m); `default_kp` otherwise; damping ratio `dampratio`.
    scene_camera: (position, look-at point) of the fixed camera, world frame.
    wrist_camera: (position, look-at point) in arms[0].ee_link's frame.
    action_mode, control_hz: the env's defaults: "absolute" joint targets, or "velocity" (arm
        joints in rad/s relative to the measured position, grippers absolute; DROID's convention).
    """

    base_pos: Vec3
    home: dict[str, float]
    arms: tuple[Arm, ...]
    scene_camera: tuple[Vec3, Vec3]
    wrist_camera: tuple[Vec3, Vec3]
    action_mode: str = "absolute"
    control_hz: float = 10.0
    table_x: tuple[float, float] = (-0.4, 1.1)  # near and far edge of the table (m)
    idle: dict[str, float] = field(default_factory=dict)  # posture of a bimanual robot's unused arm
    ik_range: dict[str, tuple[float, float]] = field(default_factory=dict)  # joints the expert keeps
    # inside part of their range (e.g. a humanoid's shoulder roll, so the arm stays off the torso)
    hover: float = 0.1  # m above the grasp point where the expert starts its descent
    clearance: float = 0.06  # m the carried object clears the container's rim by
    grasp_yaw: float | None = None  # rad, world yaw of the closing axis the expert grasps nearest to
    # (about where the hand's points at home): of an object's symmetric grasps it takes the nearest,
    # so the grasp turns continuously with the object. None: the grasp IK reaches best (the G1's
    # reach differs so much across its workspace that no one reference serves both arms)
    approach_tilts: tuple[float, ...] = (0.0,)  # rad the grasp approach may lean from vertical, away
    # from the base; the expert takes the one whose grasp and place poses IK reaches best
    link_clearance: dict[str, float] = field(default_factory=dict)  # link -> lowest z (m) of its origin
    # that the expert's grasp choice accepts (a seated G1's elbows reach the table top otherwise)
    min_grasp_height: float = 0.012  # m, lowest TCP height when grasping (fingertips clear the table)
    max_joint_speed: float = 1.5  # rad/s (m/s) the expert's joint targets move at most
    speed: float = 0.3  # m/s of the expert's TCP setpoint (times a per-seed factor)
    action_noise: float = 0.01  # rad, `morphformer collect`'s default DART noise on the arm joints' targets
    # (0.01 kept every built-in expert's success; 0.02 cost the Panda's can 2 of 30, 0.04 a third)
    self_collision: bool = True  # False: the robot's links pass through each other (derived rigs: the
    # expert's IK plans no path around the arm's own links, nor did their descriptions promise clear ones)
    default_kp: float = 300.0
    kp: dict[str, float] = field(default_factory=dict)
    dampratio: float = 1.0
    armature: float = 0.1
    rgba: tuple[float, float, float, float] = (0.82, 0.82, 0.85, 1.0)


_PANDA_HAND = Arm(
    joints=tuple(f"panda_joint{i}" for i in range(1, 8)),
    ee_link="panda_hand",
    tcp=(0.0, 0.0, 0.1034),
    approach=(0.0, 0.0, 1.0),
    closing=(0.0, 1.0, 0.0),
    gripper="panda_finger_joint1",
    gripper_open=0.04,
    gripper_closed=0.0,
)


def _g1_arm(side: str) -> Arm:
    return Arm(
        joints=tuple(
            f"{side}_{j}_joint"
            for j in (
                "shoulder_pitch",
                "shoulder_roll",
                "shoulder_yaw",
                "elbow",
                "wrist_roll",
                "wrist_pitch",
                "wrist_yaw",
            )
        ),
        ee_link=f"{side}_gripper_hand",
        tcp=(0.0, 0.0, 0.09),
        approach=(0.0, 0.0, 1.0),
        closing=(0.0, 1.0, 0.0),
        gripper=f"{side}_gripper_joint",
        gripper_open=0.035,
        gripper_closed=0.0,
    )


RIGS: dict[str, RobotRig] = {
    "panda": RobotRig(
        base_pos=(0.0, 0.0, 0.0),
        home={"panda_joint2": -0.6, "panda_joint4": -2.4, "panda_joint6": 1.8, "panda_joint7": 0.785},
        arms=(_PANDA_HAND,),
        action_mode="absolute",
        control_hz=15.0,  # DROID's rate; position targets (the benchmark binds them as `delta`)
        grasp_yaw=-np.pi / 2,
        scene_camera=((0.95, -0.42, 0.5), (0.42, 0.0, 0.05)),
        wrist_camera=((0.06, 0.0, 0.02), (0.0, 0.0, 0.25)),
        default_kp=400.0,
        kp={"panda_joint5": 150.0, "panda_joint6": 150.0, "panda_joint7": 150.0, "panda_finger_joint1": 800.0},
    ),
    "so101": RobotRig(
        base_pos=(0.0, 0.0, 0.0),
        # wrist_roll pi/2: the jaws side by side, the moving one on the left (at the official zero it is on top)
        home={"shoulder_lift": -0.3, "elbow_flex": 0.3, "wrist_flex": 1.2, "wrist_roll": 1.5708, "gripper": 0.2},
        # TCP 2 cm off the fixed jaw's face: the fruit (r 1.9 cm) is grasped lying against it, so the
        # closing revolute jaw does not sweep it out towards the tips (3 cm: 92 % expert successes)
        arms=(
            Arm(
                ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"),
                "gripper",
                tcp=(0.07, 0.02, 0.0),
                approach=(1.0, 0.0, 0.0),
                closing=(0.0, 1.0, 0.0),
                gripper="gripper",
                gripper_open=1.5,
                gripper_closed=0.0,
            ),
        ),
        scene_camera=((0.5, -0.32, 0.3), (0.2, 0.0, 0.02)),
        wrist_camera=((0.0, 0.0, 0.035), (0.1, 0.012, 0.0)),
        hover=0.06,
        clearance=0.03,
        approach_tilts=(0.35,),
        speed=0.15,
        default_kp=30.0,
        kp={"gripper": 1.5},
        armature=0.01,
    ),
    "g1_dex1": RobotRig(
        base_pos=(0.0, 0.0, -0.12),
        table_x=(0.075, 1.0),  # seated at the table edge
        home={
            "left_shoulder_pitch_joint": -0.8,
            "right_shoulder_pitch_joint": -0.8,
            "left_shoulder_roll_joint": 0.2,
            "right_shoulder_roll_joint": -0.2,
            "left_wrist_pitch_joint": -0.8,
            "right_wrist_pitch_joint": -0.8,
        },
        arms=(_g1_arm("left"), _g1_arm("right")),
        scene_camera=((0.06, 0.0, 0.46), (0.4, 0.0, 0.0)),  # a head camera
        wrist_camera=((0.05, 0.0, 0.0), (0.0, 0.0, 0.25)),
        ik_range={"left_shoulder_roll_joint": (-0.45, 1.2), "right_shoulder_roll_joint": (-1.2, 0.45)},
        idle={
            "left_shoulder_roll_joint": 0.7,
            "right_shoulder_roll_joint": -0.7,
            "left_shoulder_pitch_joint": -0.5,
            "right_shoulder_pitch_joint": -0.5,
        },
        link_clearance={"left_elbow_link": 0.04, "right_elbow_link": 0.04},  # elbow sphere r 2.6 cm
        clearance=0.045,  # over the box's 6.5 cm walls: carrying higher took poses out of one arm's reach
        hover=0.07,
        approach_tilts=(0.3, 0.6, 0.9, 1.2),
        default_kp=200.0,
        kp={"left_gripper_joint": 1000.0, "right_gripper_joint": 1000.0},
    ),
}
