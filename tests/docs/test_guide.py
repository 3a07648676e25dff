"""docs/guide/own-robot.md runs as written (with tiny step counts), so that the guide cannot rot.

The page's blocks, in order: `guide-file=PATH` blocks are written to PATH; each line of a
`bash guide` block runs in this process (`morphformer ...` through the CLI's `main`, `python -m M`
and `python FILE` through runpy); the `guide-background` block (the server) runs as a subprocess
until the page is done. Appended for speed: `--steps=2` to train, `--trials 2` to eval; the
server's port 8000 becomes a free one.
"""

from __future__ import annotations

import os
import re
import runpy
import shlex
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from morphformer.cli import main

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "guide" / "own-robot.md"
BLOCK = re.compile(r"^```(\w+) (guide(?:-file=\S+|-background)?)\n(.*?)^```$", re.S | re.M)
TINY = {"train": ["--steps=2"], "eval": ["--trials", "2"]}


def blocks() -> list[tuple[str, str]]:
    """(marker, text) of the page's runnable blocks, in order."""
    return [(marker, text) for _, marker, text in BLOCK.findall(GUIDE.read_text())]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _run_line(line: str, monkeypatch) -> None:
    argv = shlex.split(line)
    if argv[0] == "morphformer":
        assert main(argv[1:] + TINY.get(argv[1], [])) == 0, line
    elif argv[:2] == ["python", "-m"]:
        monkeypatch.setattr(sys, "argv", argv[2:])
        runpy.run_module(argv[2], run_name="__main__")
    else:
        assert argv[0] == "python", f"the guide's commands are morphformer or python lines: {line}"
        monkeypatch.setattr(sys, "argv", argv[1:])
        runpy.run_path(argv[1], run_name="__main__")


def _start_server(line: str, port: int) -> subprocess.Popen:
    argv = shlex.split(line.replace("8000", str(port)))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    server = subprocess.Popen(
        [sys.executable, "-m", "morphformer.cli", *argv[1:]], env=env, text=True, stdout=subprocess.PIPE
    )
    ready = server.stdout.readline()  # "serving <dir> on ws://...": the model is loaded
    assert "ws://" in ready, f"the server did not start: {ready!r}"
    return server


def test_the_page_has_every_step():
    markers = [marker for marker, _ in blocks()]
    assert markers.count("guide-background") == 1
    assert {"guide-file=example/train.yaml", "guide-file=example/adapter.yaml"} <= set(markers)
    commands = [line.split()[1] for marker, text in blocks() if marker == "guide" for line in text.splitlines()]
    for step in ("import", "check", "train", "eval", "report"):
        assert step in commands


@pytest.mark.slow
def test_the_guide_runs_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    port, server = _free_port(), None
    try:
        for marker, text in blocks():
            if marker.startswith("guide-file="):
                path = Path(marker.removeprefix("guide-file="))
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text.replace("8000", str(port)))
            elif marker == "guide-background":
                server = _start_server(text.strip(), port)
            else:
                for line in filter(None, map(str.strip, text.splitlines())):
                    _run_line(line, monkeypatch)
    finally:
        if server is not None:
            server.terminate()
            server.wait(timeout=30)
    out = capsys.readouterr().out
    assert "ok: the bindings check out" in out and "reached:" in out
    assert (tmp_path / "runs" / "reacher_eval" / "summary.json").is_file()
    assert "| reacher |" in (tmp_path / "runs" / "reacher_report" / "table.md").read_text()
