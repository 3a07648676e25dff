"""The study's status line: which condition runs, its ETA, the study's ETA.

Work is counted in units of two kinds, training steps and trials. An ETA is the units left times
seconds per unit: measured in this session once some units of that kind have run, the cost
model's estimate (study/runner.py COSTS) before. On a terminal the line is redrawn every second;
elsewhere (a log file, a pipe) one line is written every LOG_INTERVAL seconds.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager

from morphformer.progress import LOG_INTERVAL

KINDS = ("train", "trial")
UNIT = {"train": "steps", "trial": "trials"}


def format_duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class StudyProgress:
    """`remaining[i]`: units of each kind job i still has to run; `seconds_per_unit`: the estimate."""

    def __init__(
        self,
        study: str,
        labels: Sequence[str],
        remaining: Sequence[Mapping[str, int]],
        seconds_per_unit: Mapping[str, float],
        stream=None,
        interval: float | None = None,
    ):
        self.study, self.labels = study, list(labels)
        self.remaining = [dict(r) for r in remaining]
        self.estimate = dict(seconds_per_unit)
        self.measured = {kind: [0.0, 0] for kind in KINDS}  # seconds, units, of finished stages
        self.stream = stream or sys.stderr
        self.interactive = getattr(self.stream, "isatty", lambda: False)()
        self.interval = interval or (1.0 if self.interactive else LOG_INTERVAL)
        self.current: tuple[int, str, Callable[[], int], float, int] | None = None  # job, kind, done(), start, units
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread: threading.Thread | None = None

    def __enter__(self) -> StudyProgress:
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop.set()
        if self.thread is not None:
            self.thread.join()
        if self.interactive:
            self.stream.write("\n")

    def _loop(self) -> None:
        while not self.stop.wait(self.interval):
            line = self.line()
            if line:
                self.stream.write(f"\r\x1b[K{line}" if self.interactive else line + "\n")
                self.stream.flush()

    @contextmanager
    def stage(self, job: int, kind: str, done: Callable[[], int]):
        """While the block runs, `done()` says how many of job's `kind` units this stage finished."""
        with self.lock:
            self.current = (job, kind, done, time.perf_counter(), self.remaining[job].get(kind, 0))
        try:
            yield
        finally:
            with self.lock:
                units, seconds = self._done(), time.perf_counter() - self.current[3]
                self.measured[kind][0] += seconds
                self.measured[kind][1] += units
                self.remaining[job][kind] = max(0, self.remaining[job].get(kind, 0) - units)
                self.current = None

    def finish(self, job: int) -> None:
        with self.lock:
            self.remaining[job] = dict.fromkeys(KINDS, 0)

    def _done(self) -> int:
        try:
            return max(0, int(self.current[2]()))
        except (OSError, ValueError):  # a file being written; the next tick reads it
            return 0

    def _rate(self, kind: str, done: int = 0, elapsed: float = 0.0) -> float:
        seconds, units = self.measured[kind]
        seconds, units = seconds + elapsed, units + done
        return seconds / units if units else self.estimate[kind]

    def eta(self) -> tuple[float, float]:
        """(seconds left of the running job, seconds left of the study)."""
        with self.lock:
            done, elapsed, running, kind = 0, 0.0, None, None
            if self.current is not None:
                running, kind = self.current[0], self.current[1]
                done, elapsed = self._done(), time.perf_counter() - self.current[3]
            rates = {k: self._rate(k, done, elapsed) if k == kind else self._rate(k) for k in KINDS}
            left = [
                sum(max(0, units - (done if (i, k) == (running, kind) else 0)) * rates[k] for k, units in r.items())
                for i, r in enumerate(self.remaining)
            ]
            return (left[running] if running is not None else 0.0), sum(left)

    def line(self) -> str:
        with self.lock:
            current = self.current
        if current is None:
            return ""
        job, kind, _, _, units = current
        with self.lock:
            done = self._done()
        job_left, total_left = self.eta()
        return (
            f"study {self.study}: {self.labels[job]} ({job + 1}/{len(self.labels)}) {kind} {done}/{units} {UNIT[kind]}, "
            f"ETA {format_duration(job_left)}; study ETA {format_duration(total_left)}"
        )
