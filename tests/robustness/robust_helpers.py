"""Helpers of the bad-input tests: run a command, check its one error line, check nothing changed.

Every case in docs/design/robustness.md has a test here (or beside its module): the command exits
with status 2, prints exactly one line `error: <problem>; <fix>` on stderr and no traceback, and
leaves every file it was given (and its output folder) as it was.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from morphformer.cli import main

TASK = "put the cube in the bowl"  # the checkpoint fixture's task (conftest.py `run`)


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    """`morphformer ARGV` in this process -> (exit status, stdout, stderr)."""
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def error_line(err: str) -> str:
    """The one line of stderr, which must be an `error: ...` line (no traceback, nothing else)."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def assert_bad_input(result: tuple[int, str, str], *texts: str) -> str:
    """Exit 2, one error line containing every text; returns the line."""
    code, _, err = result
    line = error_line(err)
    assert code == 2, (code, err)
    for text in texts:
        assert text in line, (text, line)
    return line


def snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every file under root -> (size, mtime_ns): equal before and after = nothing written or changed."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            stat = path.stat()
            out[str(path.relative_to(root))] = (
                stat.st_size if path.is_file() else -1,
                stat.st_mtime_ns if path.is_file() else 0,
            )
    return out


def write_urdf(
    path: Path, joints: str, links: tuple[str, ...] = ("base", "l1"), name: str = "r", link_xml: dict | None = None
) -> Path:
    """A URDF with the given links (optional inner xml per link) and joint xml."""
    link_xml = link_xml or {}
    body = "\n".join(f'<link name="{link}">{link_xml.get(link, "")}</link>' for link in links)
    path.write_text(f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}\n{joints}\n</robot>\n')
    return path


def revolute(name: str = "j1", parent: str = "base", child: str = "l1", axis: str = "0 0 1", rpy: str = "0 0 0") -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.1" rpy="{rpy}"/><axis xyz="{axis}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    )


def copy_run(run: Path, tmp_path: Path) -> Path:
    """A copy of the `run` fixture's run folder, to damage."""
    shutil.copytree(run / "run", tmp_path / "run")
    return tmp_path / "run"


def resume(capsys, run_root: Path, folder: Path, *extra):
    """`morphformer train --resume` of the fixture's config into `folder`, to step 4."""
    return run_cli(
        capsys,
        "train",
        "--config",
        run_root / "c.yaml",
        "--output",
        folder,
        "--resume",
        "steps=4",
        "--no-progress",
        *extra,
    )
