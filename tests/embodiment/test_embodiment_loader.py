"""Loader rules: default action joints, contact fallbacks, descriptors, built-ins, MJCF mapping."""

import math
from pathlib import Path

import numpy as np
import pytest
from urdf_helpers import CONTACT

from morphformer.embodiment import DESCRIPTOR_FEATURES, SPD_UNREACHABLE, load_embodiment
from morphformer.embodiment.descriptors import DEFAULT_CONTACT
from morphformer.embodiment.errors import UnknownJointError
from morphformer.embodiment.mjcf import solref_to_stiffness_damping

PAPER_PANDA_JOINT1 = [0, 1, 0, 0, 1, -2.9671, 2.9671, 6.90776, 1, 1, 0.1, 10.30895]


def test_panda_joint1_descriptor_is_the_papers_example():
    emb = load_embodiment("panda")
    assert emb.descriptors.shape == (8, len(DESCRIPTOR_FEATURES))
    np.testing.assert_allclose(emb.descriptors[0], PAPER_PANDA_JOINT1, atol=1e-4)


def test_panda_is_a_chain_of_8_with_the_gripper_as_one_node():
    emb = load_embodiment("panda")
    assert emb.joint_names[-1] == "panda_finger_joint1"  # the mimic finger is collapsed
    chain = np.abs(np.subtract.outer(np.arange(8), np.arange(8))) <= 1
    np.testing.assert_array_equal(emb.adjacency, chain)
    np.testing.assert_array_equal(emb.spd, np.abs(np.subtract.outer(np.arange(8), np.arange(8))))


def test_so101_has_6_nodes_and_g1_dex1_16_with_shoulders_at_spd_2():
    assert load_embodiment("so101").num_joints == 6
    g1 = load_embodiment("g1_dex1")
    assert g1.num_joints == 16
    left, right = g1.joint_names.index("left_shoulder_pitch_joint"), g1.joint_names.index("right_shoulder_pitch_joint")
    assert g1.spd[left, right] == 2 and not g1.adjacency[left, right]


def test_g1_dex1_default_order_is_left_arm_right_arm_left_gripper_right_gripper():
    names = load_embodiment("g1_dex1").joint_names
    assert all(n.startswith("left_") for n in names[:7]) and "gripper" not in "".join(names[:14])
    assert all(n.startswith("right_") for n in names[7:14])
    assert names[14:] == ["left_gripper_joint", "right_gripper_joint"]


def test_urdf_default_action_joints_are_movable_non_mimics_in_file_order(make_urdf):
    path = make_urdf(
        [
            ("j_b", "revolute", "base", "l1"),
            ("fixed", "fixed", "l1", "l2"),
            ("j_a", "prismatic", "l2", "l3"),
            (
                "j_a_mimic",
                "prismatic",
                "l2",
                "l4",
                '<axis xyz="0 1 0"/><limit lower="0" upper="1"/><mimic joint="j_a"/>',
            ),
            ("j_c", "continuous", "l3", "l5"),
        ]
    )
    assert load_embodiment(path).joint_names == ["j_b", "j_a", "j_c"]


def test_action_joints_argument_overrides_default_and_order(make_urdf):
    path = make_urdf([("a", "revolute", "base", "l1"), ("b", "revolute", "l1", "l2"), ("c", "revolute", "l2", "l3")])
    emb = load_embodiment(path, ["c", "a"])
    assert emb.joint_names == ["c", "a"]
    assert emb.adjacency[0, 1]  # b is contracted: a is c's nearest action-joint ancestor


def test_continuous_joint_limits_are_plus_minus_pi(make_urdf):
    emb = load_embodiment(make_urdf([("spin", "continuous", "base", "wheel")]))
    assert (emb.joints[0].lower, emb.joints[0].upper) == (-math.pi, math.pi)
    assert emb.descriptors[0, 5:7].tolist() == [-math.pi, math.pi]


def test_contact_comes_from_child_link_else_first_contact_else_defaults(make_urdf):
    other = CONTACT["finger"].replace('"0.7"', '"0.3"').replace("<friction_anchor/>", "")
    finger = CONTACT["finger"].replace("</contact>", '<contact_cfm value="0.001"/><contact_erp value="0.4"/></contact>')
    path = make_urdf(
        [("a", "revolute", "base", "l1"), ("b", "revolute", "l1", "finger"), ("c", "revolute", "l1", "pad")],
        contacts={"finger": finger, "pad": other},
    )
    a, b, c = load_embodiment(path).joints
    assert (b.contact.source, b.contact.lateral_friction, b.contact.friction_anchor) == ("link", 0.7, True)
    assert (c.contact.source, c.contact.lateral_friction, c.contact.friction_anchor) == ("link", 0.3, False)
    assert (b.contact.contact_cfm, b.contact.contact_erp, c.contact.contact_cfm) == (0.001, 0.4, None)
    assert (a.contact.source, a.contact.lateral_friction) == ("robot", 0.7)  # the first <contact> in the file
    no_contact = load_embodiment(make_urdf([("a", "revolute", "base", "l1")], name="bare")).joints[0].contact
    assert no_contact == DEFAULT_CONTACT


def test_descriptor_columns_follow_table_1(make_urdf):
    path = make_urdf(
        [("p", "prismatic", "base", "finger", '<axis xyz="0 2 0"/><limit lower="-0.5" upper="0.25"/>')],
        contacts={"finger": CONTACT["finger"]},
    )
    row = dict(zip(DESCRIPTOR_FEATURES, load_embodiment(path).descriptors[0], strict=True))
    assert row == pytest.approx(
        {
            "type_pris": 1,
            "type_rev": 0,
            "ax": 0,
            "ay": 1,
            "az": 0,
            "hard_lower": -0.5,
            "hard_upper": 0.25,
            "damping_log": math.log(50),
            "friction_anchor": 1,
            "lateral_friction": 0.7,
            "spinning_friction": 0.2,
            "stiffness_log": math.log(500),
        }
    )


SCENE_MJCF = """
<mujoco model="arm_scene">
  <compiler angle="radian"/>
  <default><geom solref="0.01 0.5" friction="0.9 0.02 0.001"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <camera name="front" pos="1 0 1" xyaxes="0 1 0 -1 0 1"/>
    <body name="link1" pos="0 0 0.1">
      <joint name="shoulder" type="hinge" axis="0 0 1" range="-2 2"/>
      <geom type="capsule" size="0.03 0.1" solref="-5000 -80" friction="0.6 0.01 0.0002"/>
      <body name="link2" pos="0 0 0.2">
        <joint name="elbow" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
        <geom type="capsule" size="0.03 0.1"/>
        <body name="finger" pos="0 0 0.2">
          <joint name="slide" type="slide" axis="1 0 0" range="0 0.04"/>
          <geom type="box" size="0.01 0.01 0.02"/>
        </body>
      </body>
    </body>
    <body name="cube" pos="0.5 0 0.05"><freejoint name="cube_free"/><geom type="box" size="0.02 0.02 0.02"/></body>
    <body name="cabinet" pos="-0.5 0 0.3"><geom type="box" size="0.2 0.2 0.3"/>
      <body name="door" pos="0.2 0 0"><joint name="door_hinge" type="hinge" axis="0 0 1" range="0 1.6"/>
        <geom type="box" size="0.01 0.2 0.3"/></body>
    </body>
  </worldbody>
  <actuator>
    <position name="a_slide" joint="slide"/>
    <position name="a_shoulder" joint="shoulder"/>
    <position name="a_elbow" joint="elbow"/>
  </actuator>
</mujoco>
"""


def test_mjcf_action_joints_are_actuated_joints_in_actuator_order(tmp_path):
    path = tmp_path / "arm_scene.xml"
    path.write_text(SCENE_MJCF)
    emb = load_embodiment(path)
    assert emb.joint_names == ["slide", "shoulder", "elbow"]  # not the cube's free joint, not the door
    assert emb.cameras == ("front",)
    shoulder, elbow = emb.joints[1], emb.joints[2]
    assert (shoulder.lower, shoulder.upper, shoulder.axis) == (-2, 2, (0, 0, 1))
    # negative solref is (-stiffness, -damping); positive (timeconst, dampratio) is derived (dmax 0.95)
    assert (shoulder.contact.stiffness, shoulder.contact.damping) == (5000, 80)
    assert elbow.contact.stiffness == pytest.approx(1 / (0.95 * 0.01 * 0.5) ** 2)
    assert elbow.contact.damping == pytest.approx(2 / (0.95 * 0.01))
    assert (
        elbow.contact.lateral_friction,
        elbow.contact.spinning_friction,
        elbow.contact.rolling_friction,
    ) == pytest.approx((0.9, 0.02, 0.001))
    np.testing.assert_array_equal(emb.spd, [[0, 2, 1], [2, 0, 1], [1, 1, 0]])


def test_mjcf_door_hinge_joins_the_arm_only_through_the_world(tmp_path):
    path = tmp_path / "arm_scene.xml"
    path.write_text(SCENE_MJCF)
    emb = load_embodiment(path, ["shoulder", "door_hinge"])
    assert emb.spd[0, 1] == 2  # both hang from the world: joined through the virtual root


def test_mjcf_joints_on_a_free_floating_body_are_unreachable_from_the_arm(tmp_path):
    path = tmp_path / "scene.xml"
    path.write_text(
        SCENE_MJCF.replace(
            '<geom type="box" size="0.02 0.02 0.02"/></body>',
            '<geom type="box" size="0.02 0.02 0.02"/><body name="lid"><joint name="lid_hinge" range="0 1"/>'
            '<geom type="box" size="0.02 0.02 0.002"/></body></body>',
        )
    )
    emb = load_embodiment(path, ["shoulder", "lid_hinge"])
    assert emb.spd[0, 1] == SPD_UNREACHABLE


def test_solref_mapping_matches_mujoco_defaults_used_for_urdf_without_contact():
    stiffness, damping = solref_to_stiffness_damping(np.array([0.02, 1.0]), np.array([0.9, 0.95, 0.001]))
    assert (stiffness, damping) == pytest.approx((DEFAULT_CONTACT.stiffness, DEFAULT_CONTACT.damping))


TENDON_GRIPPER_MJCF = """
<mujoco model="tendon_gripper">
  <worldbody>
    <body name="hand">
      <joint name="wrist" type="hinge" axis="0 0 1" range="-90 90"/>
      <geom type="box" size="0.02 0.05 0.02"/>
      <body name="left"><joint name="finger_left" type="slide" axis="0 1 0" range="0 0.04"/><geom type="box" size="0.01 0.01 0.02"/></body>
      <body name="right"><joint name="finger_right" type="slide" axis="0 -1 0" range="0 0.04"/><geom type="box" size="0.01 0.01 0.02"/></body>
    </body>
  </worldbody>
  <tendon><fixed name="split"><joint joint="finger_left" coef="0.5"/><joint joint="finger_right" coef="0.5"/></fixed></tendon>
  <equality><joint joint1="finger_right" joint2="finger_left"/></equality>
  <actuator><position joint="wrist"/><position tendon="split" ctrlrange="0 0.04"/></actuator>
</mujoco>
"""


def test_mjcf_tendon_actuator_drives_its_first_joint_and_joint_equality_is_a_mimic(tmp_path):
    path = tmp_path / "gripper.xml"
    path.write_text(TENDON_GRIPPER_MJCF)
    emb = load_embodiment(path)
    assert emb.name == "tendon_gripper"
    assert emb.joint_names == ["wrist", "finger_left"]
    assert emb.joints[0].upper == pytest.approx(math.pi / 2)  # MJCF degrees are read as compiled radians
    with pytest.raises(UnknownJointError, match="mimics 'finger_left'"):
        load_embodiment(path, ["wrist", "finger_right"])


def test_mjcf_joints_sharing_a_body_are_chained_and_read_that_bodys_geom(tmp_path):
    path = tmp_path / "two_dof.xml"
    path.write_text("""
<mujoco><compiler angle="radian"/><worldbody>
  <body name="shoulder">
    <joint name="pitch" axis="0 1 0" range="-1 1"/><joint name="roll" axis="1 0 0" range="-1 1"/>
    <geom type="sphere" size="0.05" friction="0.4 0.01 0.001"/>
    <body name="forearm" pos="0 0 0.3"><joint name="elbow" axis="0 1 0" range="0 2"/><geom type="sphere" size="0.04"/></body>
  </body>
</worldbody>
<actuator><motor joint="pitch"/><motor joint="roll"/><motor joint="elbow"/></actuator></mujoco>
""")
    emb = load_embodiment(path)
    np.testing.assert_array_equal(emb.spd, [[0, 1, 2], [1, 0, 1], [2, 1, 0]])
    assert [j.contact.lateral_friction for j in emb.joints] == [0.4, 0.4, 1.0]


def test_mjcf_floating_base_robot_from_gymnasium_ant_joins_its_legs_through_a_virtual_root():
    gymnasium = pytest.importorskip("gymnasium")
    ant = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "ant.xml"
    emb = load_embodiment(ant)
    hips = [i for i, n in enumerate(emb.joint_names) if n.startswith("hip")]
    assert emb.num_joints == 8 and len(hips) == 4
    assert all(emb.spd[a, b] == 2 for a in hips for b in hips if a != b)  # the torso is free-floating
    assert emb.spd.max() == 4  # ankle - hip - (virtual root) - hip - ankle
