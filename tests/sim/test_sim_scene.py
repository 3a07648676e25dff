"""Scene assembly: the embodiment's URDF, actuators per action joint, friction from <contact>."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from morphformer.errors import SimError
from morphformer.sim import make_env
from morphformer.sim.scene import _resolve_paths


def test_package_and_relative_mesh_paths_resolve_to_existing_files(tmp_path: Path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "link.stl").write_text("solid x\nendsolid x\n")
    text = '<mesh filename="package://my_robot/meshes/link.stl"/><mesh filename="meshes/link.stl"/>'
    resolved = _resolve_paths(text, tmp_path)
    assert resolved.count(f'filename="{(tmp_path / "meshes" / "link.stl").resolve()}"') == 2
    with pytest.raises(SimError, match="not found"):
        _resolve_paths('<mesh filename="package://my_robot/missing.stl"/>', tmp_path)


def test_one_position_actuator_per_action_joint_and_mimic_fingers_follow():
    env = make_env("panda", "cube_in_bowl", obs_mode="state")
    env.reset(seed=0)
    model = env.model
    assert [model.actuator(i).name for i in range(model.nu)] == env.embodiment.joint_names
    for _ in range(10):
        env.step(np.r_[env.home_position()[:-1], 0.0])  # close the gripper (on nothing)
    right = model.joint("panda_finger_joint2")
    left = model.joint("panda_finger_joint1")
    assert env.data.qpos[model.jnt_qposadr[left.id]] < 0.005
    assert env.data.qpos[model.jnt_qposadr[right.id]] == pytest.approx(
        env.data.qpos[model.jnt_qposadr[left.id]], abs=2e-3
    )


def _contact_and_geoms(embodiment: str, task: str, contact_link: str, geom_body: str):
    """(the parsed <contact> of `contact_link`, the friction rows [n, 3] of `geom_body`'s geoms) in a reset scene."""
    env = make_env(embodiment, task, obs_mode="state")
    env.reset(seed=0)
    model = env.model
    contact = {j.child_link: j.contact for j in env.embodiment.joints}[contact_link]
    frictions = [
        model.geom_friction[g] for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name == geom_body
    ]
    return contact, frictions


def test_robot_friction_comes_from_the_parsed_contact_values():
    jaw, frictions = _contact_and_geoms("so101", "orange_on_plate", "jaw", "jaw")
    assert frictions and all(f[0] == pytest.approx(jaw.lateral_friction) for f in frictions)
    assert all(f[1] == pytest.approx(jaw.spinning_friction) for f in frictions)


def test_mimic_link_takes_its_leaders_contact_values():
    left, right_frictions = _contact_and_geoms("panda", "can_in_mug", "panda_leftfinger", "panda_rightfinger")
    assert right_frictions and all(f[1] == pytest.approx(left.spinning_friction) for f in right_frictions)


def test_no_shadows_and_no_msaa():
    env = make_env("g1_dex1", "red_block_in_yellow_box", obs_mode="state")
    env.reset(seed=0)
    assert env.model.vis.quality.shadowsize == 0 and env.model.vis.quality.offsamples == 0
    assert not any(env.model.light_castshadow)
    assert env.model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC


@pytest.mark.parametrize(
    ("embodiment", "task"),
    [
        ("panda", "cube_in_bowl"),
        ("panda", "banana_in_bin"),
        ("so101", "orange_on_plate"),
        ("g1_dex1", "red_block_in_yellow_box"),
    ],
)
def test_layouts_keep_the_task_object_yaw_range_reach_and_separation(embodiment, task):
    from morphformer.sim.tasks import get_task, sample_layout

    spec = get_task(embodiment, task)
    rng = np.random.default_rng(0)
    layouts = [sample_layout(spec, rng) for _ in range(200)]
    yaws = np.array([layout.obj.yaw for layout in layouts])
    lo, hi = spec.obj_yaw
    assert yaws.min() >= lo and yaws.max() <= hi and yaws.max() - yaws.min() > 0.9 * (hi - lo)
    for layout in layouts:
        separation = np.hypot(*np.subtract(layout.obj.xy, layout.container.xy))
        assert spec.min_separation <= separation <= spec.max_separation
        for placed in (layout.obj, layout.container, *layout.distractors):
            assert np.hypot(*placed.xy) <= spec.reach


@pytest.mark.parametrize(("embodiment", "task"), [("panda", "cube_in_bowl"), ("panda", "banana_in_bin")])
def test_object_and_container_start_in_their_placement_regions_and_cover_them(embodiment, task):
    from morphformer.sim.tasks import get_task, sample_layout

    spec = get_task(embodiment, task)
    rng = np.random.default_rng(0)
    layouts = [sample_layout(spec, rng) for _ in range(200)]
    for region, placed in (
        (spec.obj_region, [lay.obj for lay in layouts]),
        (spec.container_region, [lay.container for lay in layouts]),
    ):
        xy = np.array([p.xy for p in placed])  # [200, 2]
        (x_lo, x_hi), (y_lo, y_hi) = region
        assert xy[:, 0].min() >= x_lo and xy[:, 0].max() <= x_hi and xy[:, 1].min() >= y_lo and xy[:, 1].max() <= y_hi
        assert np.ptp(xy[:, 0]) > 0.5 * (x_hi - x_lo) and np.ptp(xy[:, 1]) > 0.5 * (y_hi - y_lo)  # not one spot


def test_a_placement_region_off_the_workspace_is_an_error():
    import dataclasses

    from morphformer.sim.tasks import get_task, sample_layout

    spec = dataclasses.replace(get_task("panda", "cube_in_bowl"), obj_region=((2.0, 3.0), (0.0, 0.1)))
    with pytest.raises(SimError, match="does not fit"):
        sample_layout(spec, np.random.default_rng(0))
