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
