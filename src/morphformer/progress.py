"""Progress bars that suit where they are written: redrawn in place on a terminal; in a log file or
a pipe (CI, the quickstart's log) one plain line every `LOG_INTERVAL` seconds and a last one when
the bar closes, not megabytes of carriage-return redraws."""

from __future__ import annotations

import sys

LOG_INTERVAL = 30.0  # s between progress lines off a terminal


class _Lines:
    """The stream tqdm writes to off a terminal: each redraw ("\\r" + status + blank padding) becomes
    one line; repeats (the final redraw at close) are dropped."""

    def __init__(self, stream):
        self.stream = stream
        self.encoding = getattr(stream, "encoding", None)  # tqdm picks unicode or ASCII bars by it
        self.last = ""

    def write(self, text: str) -> None:
        line = text.lstrip("\r").rstrip()
        if line and line != self.last:
            self.stream.write(line + "\n")
            self.last = line

    def flush(self) -> None:
        self.stream.flush()


def progress_bar(**kwargs):
    """`tqdm(**kwargs)` on stderr (or `file=`): redrawn every 0.1 s on a terminal, a line every
    `LOG_INTERVAL` s elsewhere."""
    from tqdm import tqdm

    stream = kwargs.pop("file", None) or sys.stderr
    if getattr(stream, "isatty", lambda: False)():
        return tqdm(file=stream, mininterval=0.1, **kwargs)
    # maxinterval: tqdm's monitor thread redraws a bar that went quiet after this long (default 10 s)
    return tqdm(file=_Lines(stream), mininterval=LOG_INTERVAL, maxinterval=LOG_INTERVAL, **kwargs)
