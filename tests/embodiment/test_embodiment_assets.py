"""Built-in URDFs: they compile in MuJoCo and MuJoCo reads the same joints and limits as we do."""

import mujoco
import numpy as np
import pytest

from morphformer.embodiment import BUILTIN_EMBODIMENTS, load_embodiment

EXPECTED_NODES = {"panda": 8, "so101": 6, "g1_dex1": 16, "ur5e": 7, "iiwa": 8}


@pytest.mark.parametrize("name", sorted(BUILTIN_EMBODIMENTS))
def test_builtin_urdf_compiles_in_mujoco_with_our_joints_and_limits(name):
    path = BUILTIN_EMBODIMENTS[name]
    model = mujoco.MjModel.from_xml_path(str(path))
    emb = load_embodiment(name)
    assert emb.num_joints == EXPECTED_NODES[name]
    for joint in emb.joints:
        j = model.joint(joint.name)
        assert j.range == pytest.approx([joint.lower, joint.upper], abs=1e-6)
        assert np.asarray(j.axis) == pytest.approx(np.asarray(joint.axis), abs=1e-6)
    # MuJoCo keeps the mimic fingers as joints tied to their driver by a joint equality
    assert model.njnt - emb.num_joints == model.neq
    assert all(t == mujoco.mjtEq.mjEQ_JOINT for t in model.eq_type)


@pytest.mark.parametrize("name", sorted(BUILTIN_EMBODIMENTS))
def test_builtin_has_no_self_contact_at_mid_range_pose(name):
    model = mujoco.MjModel.from_xml_path(str(BUILTIN_EMBODIMENTS[name]))
    data = mujoco.MjData(model)
    data.qpos[:] = model.jnt_range.mean(axis=1)
    mujoco.mj_forward(model, data)
    touching = {(model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]) for c in data.contact[: data.ncon]}
    assert not touching, [(model.body(a).name, model.body(b).name) for a, b in touching]


GRIPPER_PADS = {
    "panda": ("panda_finger_joint1", "panda_leftfinger", "panda_rightfinger"),
    "ur5e": ("gripper_finger_joint", "gripper_leftfinger", "gripper_rightfinger"),
    "iiwa": ("gripper_finger_joint", "gripper_leftfinger", "gripper_rightfinger"),
    "g1_dex1": ("left_gripper_joint", "left_gripper_leftfinger", "left_gripper_rightfinger"),
}


@pytest.mark.parametrize("name", sorted(GRIPPER_PADS))
def test_builtin_gripper_closes_and_opens_wider_than_a_6cm_object(name):
    model = mujoco.MjModel.from_xml_path(str(BUILTIN_EMBODIMENTS[name]))
    data = mujoco.MjData(model)
    driver_name, *pads = GRIPPER_PADS[name]
    a, b = (model.body(n).id for n in pads)
    pad_a = max(g for g in range(model.ngeom) if model.geom_bodyid[g] == a)  # the jaw/pad is the body's last geom
    pad_b = max(g for g in range(model.ngeom) if model.geom_bodyid[g] == b)
    driver = next(j for j in load_embodiment(name).joints if j.name == driver_name)

    def gap(q: float) -> float:
        data.qpos[:] = 0.0
        data.qpos[model.jnt_qposadr[model.joint(driver.name).id]] = q
        for e in range(model.neq):  # mimic fingers follow their driver (multiplier 1, offset 0)
            if model.eq_obj2id[e] == model.joint(driver.name).id:
                data.qpos[model.jnt_qposadr[model.eq_obj1id[e]]] = q
        mujoco.mj_forward(model, data)
        return mujoco.mj_geomDistance(model, data, pad_a, pad_b, 1.0, None)

    assert gap(0.0) < 0.002
    assert gap(driver.upper) > 0.06


def _so101_jaw_tip_opening(q: float) -> float:
    """Distance of the moving jaw's inner tip corner from the fixed jaw's inner face (y = 0 of the gripper body)."""
    model = mujoco.MjModel.from_xml_path(str(BUILTIN_EMBODIMENTS["so101"]))
    data = mujoco.MjData(model)
    jaw_geom = max(g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body("jaw").id)
    half_length, half_thickness = model.geom_size[jaw_geom][:2]
    data.qpos[model.joint("gripper").qposadr] = q
    mujoco.mj_forward(model, data)
    tip = data.geom_xpos[jaw_geom] + data.geom_xmat[jaw_geom].reshape(3, 3) @ np.array(
        [half_length, -half_thickness, 0.0]
    )
    fixed = model.body("gripper").id
    return float((data.xmat[fixed].reshape(3, 3).T @ (tip - data.xpos[fixed]))[1])


def test_builtin_so101_jaw_closes_at_zero_and_its_tip_opens_wider_than_a_6cm_object():
    assert abs(_so101_jaw_tip_opening(0.0)) < 0.002
    assert _so101_jaw_tip_opening(load_embodiment("so101").joints[-1].upper) > 0.06


def _grasp_scene(name: str, driver_name: str, gripper_kp: float, open_q: float, cube: float, place):
    """The robot at its mid-range pose with position actuators on every action joint, the gripper at
    `open_q` and commanded closed (0), and a free cube where `place(model, data) -> (centre, frame)` puts it."""
    emb = load_embodiment(name)
    spec = mujoco.MjSpec.from_file(str(BUILTIN_EMBODIMENTS[name]))
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10  # the usual MuJoCo settings for stable friction grasps
    for joint in emb.joints:
        kp = gripper_kp if joint.name == driver_name else 2000.0
        actuator = spec.add_actuator(name=joint.name, target=joint.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.gaintype, actuator.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_AFFINE
        actuator.gainprm = [kp] + [0.0] * 9
        actuator.biasprm = [0.0, -kp, -0.1 * kp] + [0.0] * 7
    robot = spec.compile()
    data = mujoco.MjData(robot)
    data.qpos[:] = robot.jnt_range.mean(axis=1)
    data.qpos[robot.joint(driver_name).qposadr] = open_q
    for e in range(robot.neq):  # a mimic finger opens with its driver
        data.qpos[robot.jnt_qposadr[robot.eq_obj1id[e]]] = data.qpos[robot.jnt_qposadr[robot.eq_obj2id[e]]]
    mujoco.mj_forward(robot, data)
    centre, frame = place(robot, data)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, frame.ravel())
    body = spec.worldbody.add_body(name="cube", pos=centre, quat=quat)
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[cube / 2] * 3, mass=0.1)
    model = spec.compile()
    state = mujoco.MjData(model)
    state.qpos[: robot.nq] = data.qpos
    state.qpos[robot.nq : robot.nq + 7] = [*centre, *quat]
    state.ctrl[:] = [data.qpos[robot.joint(j.name).qposadr[0]] for j in emb.joints]
    state.ctrl[[j.name for j in emb.joints].index(driver_name)] = 0.0  # close
    mujoco.mj_forward(model, state)
    return model, state


def _cube_slip_when_pulled(model: mujoco.MjModel, data: mujoco.MjData, pull: np.ndarray) -> float:
    """Close on the cube without gravity, then pull it with 1 g along `pull` for 1 s; how far it moved [m]."""
    model.opt.gravity[:] = 0.0
    mujoco.mj_step(model, data, nstep=int(0.6 / model.opt.timestep))
    held_at = data.qpos[-7:-4].copy()
    model.opt.gravity[:] = 9.81 * pull
    mujoco.mj_step(model, data, nstep=int(1.0 / model.opt.timestep))
    return float(np.linalg.norm(data.qpos[-7:-4] - held_at))  # free fall would be ~5 m


@pytest.mark.parametrize("name", sorted(GRIPPER_PADS))
def test_builtin_gripper_holds_a_5cm_cube_by_friction_against_gravity(name):
    driver_name, pad_body, _ = GRIPPER_PADS[name]
    cube = 0.05

    def between_the_pads(robot, data):
        pad = max(g for g in range(robot.ngeom) if robot.geom_bodyid[g] == robot.body(pad_body).id)
        frame = data.geom_xmat[pad].reshape(3, 3)
        gap_centre = data.xpos[robot.body(pad_body).id] - frame[:, 1] * data.qpos[robot.joint(driver_name).qposadr]
        return gap_centre + frame[:, 2] * (cube / 2 + 0.002), frame  # along the fingers, clear of the palm

    open_q = next(j.upper for j in load_embodiment(name).joints if j.name == driver_name)
    model, data = _grasp_scene(name, driver_name, 300.0, open_q, cube, between_the_pads)
    out_past_the_fingertips = data.geom_xmat[-1].reshape(3, 3)[:, 2].copy()  # the cube is aligned with the pads
    assert np.linalg.norm(out_past_the_fingertips) == pytest.approx(1.0)
    assert _cube_slip_when_pulled(model, data, out_past_the_fingertips) < 0.05


@pytest.mark.parametrize("cube", [0.03, 0.05])
@pytest.mark.parametrize("pull", ["out_past_the_tips", "away_from_the_fixed_jaw"])
def test_builtin_so101_jaw_holds_3_to_5cm_cubes(cube, pull):
    def against_the_fixed_jaw(robot, data):
        frame = data.xmat[robot.body("gripper").id].reshape(3, 3)
        return data.xpos[robot.body("gripper").id] + frame @ np.array([0.045, cube / 2 + 0.001, 0.0]), frame

    # gentle jaw gain, as a position-controlled STS3215 servo squeezes; opened as the sim opens it (1.5 rad: at
    # 1.2 the jaw would start 1.4 cm inside a 5 cm cube, and how that resolves depends on the wrist's roll)
    model, data = _grasp_scene("so101", "gripper", 1.5, 1.5, cube, against_the_fixed_jaw)
    frame = data.xmat[model.body("gripper").id].reshape(3, 3)
    direction = frame[:, 0] if pull == "out_past_the_tips" else frame[:, 1]
    assert _cube_slip_when_pulled(model, data, direction.copy()) < 0.05


# a finger link and a point at table height in front of the robot (base frame; g1: pelvis frame)
TABLE_POINTS = {
    "panda": ("panda_leftfinger", (0.5, 0.0, 0.05)),
    "ur5e": ("gripper_leftfinger", (0.5, 0.0, 0.05)),
    "iiwa": ("gripper_leftfinger", (0.55, 0.0, 0.1)),
    "so101": ("jaw", (0.22, 0.0, 0.03)),
    "g1_dex1": ("left_gripper_leftfinger", (0.35, 0.15, 0.0)),
}


@pytest.mark.parametrize("name", sorted(TABLE_POINTS))
def test_builtin_arm_reaches_a_table_point_in_front_within_its_limits(name):
    body_name, point = TABLE_POINTS[name]
    model = mujoco.MjModel.from_xml_path(str(BUILTIN_EMBODIMENTS[name]))
    data = mujoco.MjData(model)
    body, target = model.body(body_name).id, np.array(point)
    data.qpos[:] = model.jnt_range.mean(axis=1)
    jac = np.zeros((3, model.nv))
    for _ in range(200):  # damped least-squares IK, clipped to the joint limits
        mujoco.mj_forward(model, data)
        mujoco.mj_jacBody(model, data, jac, None, body)
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(3), target - data.xpos[body])
        data.qpos[:] = np.clip(data.qpos + 0.5 * step, model.jnt_range[:, 0], model.jnt_range[:, 1])
    mujoco.mj_forward(model, data)
    assert np.linalg.norm(target - data.xpos[body]) < 0.005
