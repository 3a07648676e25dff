"""files.replacing / write_atomic: a file is either its old or its new self, and nothing is left beside it."""

from pathlib import Path

import pytest

from morphformer.files import replacing, write_atomic


def test_write_atomic_replaces_the_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "result.json"
    write_atomic(path, "old")
    write_atomic(path, "new")
    assert path.read_text() == "new"
    assert sorted(p.name for p in path.parent.iterdir()) == ["result.json"]


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path: Path) -> None:
    path = tmp_path / "result.json"
    write_atomic(path, "old")
    with pytest.raises(OSError, match="disk full"), replacing(path) as tmp:
        tmp.write_text("half a fi")
        raise OSError("disk full")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]


def test_a_block_that_raises_before_writing_leaves_nothing(tmp_path: Path) -> None:
    path = tmp_path / "result.json"
    with pytest.raises(ValueError), replacing(path):
        raise ValueError("serialiser failed")
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []
