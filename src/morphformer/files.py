"""Small file helpers shared by the packages that write results and configs."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """Yields a temporary path in `path`'s folder to write to; renames it onto `path` in one step when
    the block ends, so a reader (or a run killed mid-write) never sees half a file. If the block raises
    (a full disk, a failed serialiser), the temporary file is removed and `path` is left as it was."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)


def write_atomic(path: Path, text: str) -> None:
    """`text` into `path` through a temporary file and one rename (`replacing`)."""
    with replacing(path) as tmp, tmp.open("w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
