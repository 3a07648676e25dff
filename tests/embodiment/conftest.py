"""`make_urdf`: write a small URDF from a joint list (urdf_helpers.py builds the text)."""

from pathlib import Path

import pytest
from urdf_helpers import urdf_text


@pytest.fixture
def make_urdf(tmp_path):
    def make(joints, contacts=None, name="test_robot", doctype="") -> Path:
        path = tmp_path / f"{name}.urdf"
        path.write_text(urdf_text(joints, contacts, name, doctype))
        return path

    return make
