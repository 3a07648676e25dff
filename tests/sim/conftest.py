"""A toy arm (yaw, two pitch joints, a mimic parallel gripper) registered as `toy_arm`, so the
scene/task/success framework is tested without the built-in robots."""

from pathlib import Path

import numpy as np
import pytest

from morphformer.embodiment.core import ContactParams, Embodiment, Joint
from morphformer.sim import robots, tasks

_INERTIA = '<inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/>'


def _link(name: str, mass: float, box: str, z: float, contact: str = "") -> str:
    return (
        f'<link name="{name}">{contact}<inertial><mass value="{mass}"/>{_INERTIA}</inertial>'
        f'<collision><origin xyz="0 0 {z}"/><geometry><box size="{box}"/></geometry></collision></link>'
    )


TOY_URDF = f"""<?xml version="1.0"?>
<robot name="toy_arm">
  {_link("base", 2.0, "0.1 0.1 0.1", 0.05)}
  {_link("l1", 0.5, "0.05 0.05 0.1", 0.05)}
  {_link("l2", 0.5, "0.04 0.04 0.3", 0.15)}
  {_link("l3", 0.5, "0.04 0.04 0.3", 0.15)}
  {_link("hand", 0.2, "0.03 0.08 0.02", 0.0)}
  {_link("left_finger", 0.02, "0.01 0.01 0.04", 0.02, '<contact><lateral_friction value="1.2"/></contact>')}
  {_link("right_finger", 0.02, "0.01 0.01 0.04", 0.02)}
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" effort="50" velocity="2"/></joint>
  <joint name="shoulder" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="50" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="50" velocity="2"/></joint>
  <joint name="wrist_fixed" type="fixed"><parent link="l3"/><child link="hand"/><origin xyz="0 0 0.3"/></joint>
  <joint name="finger" type="prismatic"><parent link="hand"/><child link="left_finger"/>
    <origin xyz="0 0.01 0.01"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
  <joint name="finger_mimic" type="prismatic"><parent link="hand"/><child link="right_finger"/>
    <origin xyz="0 -0.01 0.01"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
    <mimic joint="finger"/></joint>
</robot>
"""

_DEFAULT = ContactParams(0.5, 0.01, 0.0, 30000.0, 1000.0, False, "default")
_JOINTS = (
    ("yaw", "revolute", (0, 0, 1), -2.8, 2.8, "base", "l1", _DEFAULT),
    ("shoulder", "revolute", (0, 1, 0), -1.5, 1.5, "l1", "l2", _DEFAULT),
    ("elbow", "revolute", (0, 1, 0), -2.5, 2.5, "l2", "l3", _DEFAULT),
    (
        "finger",
        "prismatic",
        (0, 1, 0),
        0.0,
        0.04,
        "hand",
        "left_finger",
        ContactParams(1.2, 0.01, 0.0, 30000.0, 1000.0, False, "link"),
    ),
)

TOY_RIG = robots.RobotRig(
    base_pos=(0.0, 0.0, 0.0),
    home={"shoulder": 0.3, "elbow": 1.2},
    arms=(robots.Arm(("yaw", "shoulder", "elbow"), "hand", (0, 0, 0.05), (0, 0, 1), (0, 1, 0), "finger", 0.04, 0.0),),
    scene_camera=((1.1, 0.0, 0.6), (0.35, 0.0, 0.0)),
    wrist_camera=((0.0, 0.0, 0.02), (0.0, 0.0, 0.3)),
)
TOY_TASK = tasks.Task(
    "toy_arm",
    "cube_in_bowl",
    "put the cube in the bowl",
    tasks.CUBE,
    tasks.BOWL,
    workspace=((0.2, 0.6), (-0.3, 0.3)),
    distractor_objects=(tasks.BALL, tasks.CAN),
    distractor_containers=(tasks.BIN,),
    time_limit=4.0,
)


@pytest.fixture
def toy_arm(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Embodiment:
    """The toy arm's Embodiment, with its rig and one task registered for the test."""
    urdf = tmp_path / "toy_arm.urdf"
    urdf.write_text(TOY_URDF)
    joints = tuple(Joint(*spec) for spec in _JOINTS)
    n = len(joints)
    monkeypatch.setitem(robots.RIGS, "toy_arm", TOY_RIG)
    monkeypatch.setitem(tasks.TASKS, ("toy_arm", "cube_in_bowl"), TOY_TASK)
    return Embodiment("toy_arm", joints, np.eye(n, dtype=bool), np.zeros((n, n), np.int64), np.zeros((n, 12)), urdf)
