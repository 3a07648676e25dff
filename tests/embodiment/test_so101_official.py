"""The built-in so101 moves as the official SO-101 description (TheRobotStudio's `so101_new_calib`, the
one LeRobot's SO-101 simulation ships): a joint angle means the same arm pose in both.

The official kinematics are restated below as facts (joint origins, rpy, axes); no file is copied.
Its base faces -y, ours faces +x, and the base plates differ in height, so the two are compared in
our base frame relative to the shoulder-pan joint: the wrist-roll joint's position, and the axis of
every joint (the wrist-roll and jaw axes together fix the gripper's orientation).
"""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from morphformer.embodiment import BUILTIN_EMBODIMENTS, load_embodiment

# name, origin xyz (m) and rpy (rad) in the parent link, axis (z of the joint frame), limits (rad)
OFFICIAL = (
    ("shoulder_pan", (0.0207909, -0.0230745, 0.0948817), (-3.14159, 0.0, 1.5708), (-1.91986, 1.91986)),
    ("shoulder_lift", (-0.0303992, -0.0182778, -0.0542), (-1.5708, -1.5708, 0.0), (-1.74533, 1.74533)),
    ("elbow_flex", (-0.11257, -0.028, 0.0), (0.0, 0.0, 1.5708), (-1.69, 1.69)),
    ("wrist_flex", (-0.1349, 0.0052, 0.0), (0.0, 0.0, -1.5708), (-1.65806, 1.65806)),
    ("wrist_roll", (0.0, -0.0611, 0.0181), (1.5708, 0.0, 3.14159), (-2.74385, 2.84121)),
    ("gripper", (0.0202, 0.0188, -0.0234), (1.5708, 0.0, 0.0), (-0.174533, 1.74533)),
)
OFFICIAL_TO_OURS = Rotation.from_euler("z", 90, degrees=True).as_matrix()  # its forward (-y) to ours (+x)


def official_joints(q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(position, axis) of each joint in the official base frame at joint angles `q` [6]."""
    rotation, position, out = np.eye(3), np.zeros(3), []
    for (_, xyz, rpy, _), angle in zip(OFFICIAL, q, strict=True):
        position = position + rotation @ np.array(xyz)
        rotation = rotation @ Rotation.from_euler("xyz", rpy).as_matrix()
        out.append((position, rotation[:, 2]))
        rotation = rotation @ Rotation.from_euler("z", angle).as_matrix()
    return out


def builtin_joints(q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(position, axis) of each joint of our so101 in its base frame, by MuJoCo."""
    model = mujoco.MjModel.from_xml_path(str(BUILTIN_EMBODIMENTS["so101"]))
    data = mujoco.MjData(model)
    for (name, *_), angle in zip(OFFICIAL, q, strict=True):
        data.qpos[model.joint(name).qposadr] = angle
    mujoco.mj_kinematics(model, data)
    return [(data.xanchor[model.joint(n).id].copy(), data.xaxis[model.joint(n).id].copy()) for n, *_ in OFFICIAL]


def test_joint_names_order_and_limits_are_the_official_ones():
    joints = load_embodiment("so101").joints
    assert [j.name for j in joints] == [name for name, *_ in OFFICIAL]
    np.testing.assert_allclose([(j.lower, j.upper) for j in joints], [limits for *_, limits in OFFICIAL], atol=1e-5)


POSES = [np.zeros(6)] + [
    np.random.default_rng(seed).uniform([lo for *_, (lo, _) in OFFICIAL], [hi for *_, (_, hi) in OFFICIAL])
    for seed in range(5)
]


@pytest.mark.parametrize("q", POSES, ids=["zero"] + [f"random{i}" for i in range(5)])
def test_wrist_and_every_joint_axis_agree_with_the_official_description(q):
    official, ours = official_joints(q), builtin_joints(q)
    pan_official, pan_ours = official[0][0], ours[0][0]
    wrist_official = OFFICIAL_TO_OURS @ (official[4][0] - pan_official)
    np.testing.assert_allclose(ours[4][0] - pan_ours, wrist_official, atol=1e-3)  # within 1 mm
    for (name, *_), (_, axis_official), (_, axis_ours) in zip(OFFICIAL, official, ours, strict=True):
        np.testing.assert_allclose(axis_ours, OFFICIAL_TO_OURS @ axis_official, atol=1e-4, err_msg=name)


def test_the_official_directions_at_a_glance():
    """At zero: the arm stands up with the forearm forward; pan turns clockwise seen from above,
    positive lift leans the arm forward, and the jaw hinges about the horizontal axis (it opens upward)."""
    zero = builtin_joints(np.zeros(6))
    axes = {name: axis for (name, *_), (_, axis) in zip(OFFICIAL, zero, strict=True)}
    np.testing.assert_allclose(axes["shoulder_pan"], [0, 0, -1], atol=1e-6)
    np.testing.assert_allclose(axes["shoulder_lift"], [0, 1, 0], atol=1e-6)
    np.testing.assert_allclose(axes["wrist_roll"], [-1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(axes["gripper"], [0, -1, 0], atol=1e-6)
    wrist = zero[4][0] - zero[0][0]
    assert wrist[0] > 0.25 and abs(wrist[1]) < 1e-6 and 0.17 < wrist[2] < 0.18
