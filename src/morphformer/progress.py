"""Progress bars that suit where they are written: redrawn on a terminal, one line every
`LOG_INTERVAL` seconds in a log file or a pipe (CI, the quickstart's log), not megabytes of redraws."""

from __future__ import annotations

import sys

LOG_INTERVAL = 30.0  # s between progress lines off a terminal


def progress_bar(**kwargs):
    """`tqdm(**kwargs)` on stderr (or `file=`), with its redraw interval set by whether that is a terminal."""
    from tqdm import tqdm

    stream = kwargs.setdefault("file", sys.stderr)
    interactive = getattr(stream, "isatty", lambda: False)()
    return tqdm(mininterval=0.1 if interactive else LOG_INTERVAL, **kwargs)
