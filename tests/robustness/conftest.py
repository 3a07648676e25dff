"""Fixtures of the bad-input tests (helpers: robust_helpers.py)."""

from pathlib import Path

import pytest


@pytest.fixture
def workdir(tmp_path, monkeypatch) -> Path:
    """A clean current directory, so a command that wrote a default output folder would show up."""
    monkeypatch.chdir(tmp_path)
    return tmp_path
