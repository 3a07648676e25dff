"""Broken robot descriptions: `morphformer embodiment show` exits 2 with one line naming the problem."""

import json
import math

import numpy as np
import pytest
from robust_helpers import assert_bad_input, revolute, run_cli, snapshot, write_urdf

from morphformer.embodiment import load_embodiment
from morphformer.embodiment.errors import InvalidDescriptionError


def show(capsys, path, *flags):
    return run_cli(capsys, "embodiment", "show", path, "--json", *flags)


@pytest.mark.parametrize("axis", ["nan 0 1", "0 inf 0", "0 0 -inf"])
def test_non_finite_joint_axis_is_refused(axis, capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute(axis=axis))
    before = snapshot(tmp_path)
    code, out, err = show(capsys, path)
    assert_bad_input((code, out, err), "joint 'j1' <axis xyz>", "expected 3 finite numbers", axis)
    assert out == "" and snapshot(tmp_path) == before  # no NaN JSON printed, nothing written


def test_tiny_joint_axis_is_refused_without_zero_division(capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute(axis="1e-320 0 0"))
    assert_bad_input(show(capsys, path), "joint 'j1'", "too short to be a direction", "give a unit vector")


def test_short_but_usable_axis_is_normalised_with_hypot(tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute(axis="3e-5 4e-5 0"))
    assert load_embodiment(path).joints[0].axis == pytest.approx((0.6, 0.8, 0.0))


def test_non_utf8_bytes_are_one_error(capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute())
    path.write_bytes(path.read_bytes().replace(b'name="l1"', b'name="l\xff\xfe1"'))
    line = assert_bad_input(show(capsys, path), str(path), "not valid in the file's encoding", "save the file as UTF-8")
    assert "OSError" not in line


def test_joint_whose_parent_link_is_not_declared_is_refused(capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute(parent="basse"), links=("base", "l1"))
    assert_bad_input(
        show(capsys, path), "joint 'j1' has parent link 'basse'", "no <link name=...> declares", '<link name="basse"/>'
    )


def test_joint_whose_child_link_is_not_declared_is_refused(capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute(child="l2"), links=("base", "l1"))
    assert_bad_input(show(capsys, path), "joint 'j1' has child link 'l2'")


@pytest.mark.parametrize("field", ["lateral_friction", "spinning_friction", "rolling_friction"])
def test_negative_friction_is_refused(field, capsys, tmp_path):
    contact = f'<contact><{field} value="-0.5"/></contact>'
    path = write_urdf(tmp_path / "r.urdf", revolute(), link_xml={"l1": contact})
    assert_bad_input(show(capsys, path), "joint 'j1'", f"negative {field} -0.5", "friction coefficients are >= 0")


def test_non_finite_origin_rpy_is_refused(capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute(rpy="0 nan 0"))
    assert_bad_input(show(capsys, path), "<origin rpy>", "expected 3 finite numbers")


def test_unknown_axis_frame_is_refused():
    from morphformer.errors import ConfigError

    with pytest.raises(ConfigError, match="axis_frame 'world'"):
        load_embodiment("so101", axis_frame="world")


def test_valid_description_still_prints_json(capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute(axis="0 2 0"))
    code, out, err = show(capsys, path)
    assert code == 0 and err == ""
    summary = json.loads(out)
    assert summary["joint_details"][0]["axis"] == [0.0, 1.0, 0.0] and all(
        math.isfinite(v) for v in np.ravel(summary["descriptors"])
    )


def test_errors_are_invalid_description_errors(tmp_path):
    with pytest.raises(InvalidDescriptionError):
        load_embodiment(write_urdf(tmp_path / "r.urdf", revolute(axis="nan 0 0")))


# ---- issue 33: mimics, duplicate links, every number, the joint-count cap -----------------------

MIMIC_CASES = {
    "unknown target": (
        revolute("j1") + revolute("j2", "l1", "l2").replace("</joint>", '<mimic joint="nosuchjoint"/></joint>'),
        "joint 'j2' mimics 'nosuchjoint', which the description does not have",
    ),
    "cycle": (
        revolute("j1").replace("</joint>", '<mimic joint="j2"/></joint>')
        + revolute("j2", "l1", "l2").replace("</joint>", '<mimic joint="j1"/></joint>')
        + revolute("j3", "l2", "l3"),
        "mimic joints form a cycle (j1 -> j2 -> j1)",
    ),
    "fixed target": (
        '<joint name="f" type="fixed"><parent link="base"/><child link="l1"/></joint>'
        + revolute("j2", "l1", "l2").replace("</joint>", '<mimic joint="f"/></joint>')
        + revolute("j3", "l2", "l3"),
        "joint 'j2' mimics 'f', a fixed joint",
    ),
}


@pytest.mark.parametrize("case", MIMIC_CASES)
def test_a_mimic_is_resolved_or_refused(case, capsys, tmp_path):
    """(was: `<mimic joint="nosuchjoint">` accepted and the joint silently dropped)"""
    joints, message = MIMIC_CASES[case]
    path = write_urdf(tmp_path / "r.urdf", joints, links=("base", "l1", "l2", "l3"))
    assert_bad_input(show(capsys, path), message)


def test_a_link_declared_twice_is_refused(capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", revolute(), links=("base", "l1", "l1"))
    assert_bad_input(show(capsys, path), "link names used twice: l1")


@pytest.mark.parametrize(
    ("joints", "text"),
    [
        (revolute().replace('xyz="0 0 0.1"', 'xyz="nan 0 0.1"'), "<origin> (line"),
        (revolute().replace('effort="1"', 'effort="1e39"'), "effort='1e39'"),
    ],
    ids=["nan_origin_xyz", "effort_beyond_float32"],
)
def test_every_number_of_a_urdf_is_finite_and_within_float32(joints, text, capsys, tmp_path):
    path = write_urdf(tmp_path / "r.urdf", joints)
    assert_bad_input(show(capsys, path), text, "every number must be finite and within float32")


def test_an_mjcf_body_at_nan_is_refused(capsys, tmp_path):
    path = tmp_path / "r.xml"
    path.write_text(
        '<mujoco model="r"><worldbody><body name="b" pos="nan 0 0"><joint name="j" type="hinge" range="-1 1"/>'
        '<geom size="0.1"/></body></worldbody><actuator><position joint="j"/></actuator></mujoco>'
    )
    assert_bad_input(show(capsys, path), "<body name='b'> (line 1) pos='nan 0 0'", "every number must be finite")


def chain(path, joints: int):
    links = "".join(f'<link name="l{i}"/>' for i in range(joints + 1))
    body = "".join(revolute(f"j{i}", f"l{i}", f"l{i + 1}", rpy="0 0.1 0") for i in range(joints))
    path.write_text(f'<robot name="chain">{links}{body}</robot>')
    return path


def test_a_5000_joint_chain_is_refused_at_once(capsys, tmp_path):
    """(was: over 120 s in `embodiment show`) The cap is counted before any joint is read."""
    import time

    path = chain(tmp_path / "c.urdf", 5000)
    start = time.perf_counter()
    assert_bad_input(show(capsys, path), "5000 joints, more than the 1024 a description may have")
    assert time.perf_counter() - start < 5.0


def test_a_chain_at_the_cap_loads_with_its_distances():
    """1024 joints (the cap): linear-time frames and the BFS distances of a chain, checked exactly."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        emb = load_embodiment(chain(Path(folder) / "c.urdf", 1024))
    i, j = np.meshgrid(np.arange(1024), np.arange(1024), indexing="ij")
    np.testing.assert_array_equal(emb.spd, np.abs(i - j))
    # every joint turns the frame by 0.1 rad about y: joint k's z axis is at (k + 1) * 0.1 rad
    np.testing.assert_allclose(emb.joints[9].axis_base, (math.sin(1.0), 0.0, math.cos(1.0)), atol=1e-9)
