"""The study's status line: runs done, trials done, the running stages and their ETAs, the study's ETA.

Work is counted in units of two kinds, training steps and trials. An ETA is the units left times
seconds per unit: measured in this session once some units of that kind have run, the cost
model's estimate (study/runner.py COSTS) before. Several stages may run at once (a study on Ray):
the rate is then each stage's own (wall seconds per unit of one stage), and the study's ETA
divides the work left by the number of stages running. On a terminal the line is redrawn every
second; elsewhere (a log file, a pipe) one line is written every LOG_INTERVAL seconds.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

from morphformer.progress import LOG_INTERVAL

KINDS = ("train", "trial")
UNIT = {"train": "steps", "trial": "trials"}
SHOWN = 2  # running stages named on the line; the others are counted


def format_duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


@dataclass(frozen=True)
class _Stage:
    kind: str
    done: Callable[[], int]  # units of `kind` this stage finished so far
    start: float  # perf_counter
    units: int  # units of `kind` the job had left when the stage began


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
        self.trials = sum(r.get("trial", 0) for r in remaining)  # to run in this session
        self.estimate = dict(seconds_per_unit)
        self.measured = {kind: [0.0, 0] for kind in KINDS}  # seconds, units, of finished stages
        self.stream = stream or sys.stderr
        self.interactive = getattr(self.stream, "isatty", lambda: False)()
        self.interval = interval or (1.0 if self.interactive else LOG_INTERVAL)
        self.running: dict[int, _Stage] = {}  # job -> its stage now
        self.lock = threading.RLock()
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
            self.running[job] = _Stage(kind, done, time.perf_counter(), self.remaining[job].get(kind, 0))
        try:
            yield
        finally:
            with self.lock:
                stage = self.running.pop(job)
                units = self._done(stage)
                self.measured[kind][0] += time.perf_counter() - stage.start
                self.measured[kind][1] += units
                self.remaining[job][kind] = max(0, self.remaining[job].get(kind, 0) - units)

    def finish(self, job: int) -> None:
        with self.lock:
            self.remaining[job] = dict.fromkeys(KINDS, 0)

    @staticmethod
    def _done(stage: _Stage) -> int:
        try:
            return max(0, int(stage.done()))
        except (OSError, ValueError):  # a file being written; the next tick reads it
            return 0

    def _rates(self, done: Mapping[int, int], now: float) -> dict[str, float]:
        """Seconds per unit of each kind: finished stages and the running ones' progress together."""
        rates = {}
        for kind in KINDS:
            seconds, units = self.measured[kind]
            for job, stage in self.running.items():
                if stage.kind == kind:
                    seconds, units = seconds + now - stage.start, units + done[job]
            rates[kind] = seconds / units if units else self.estimate[kind]
        return rates

    def _left(self) -> tuple[dict[int, float], dict[int, int]]:
        """(seconds left per job at the current rates, units done per running stage)."""
        done = {job: self._done(stage) for job, stage in self.running.items()}
        rates = self._rates(done, time.perf_counter())
        left = {}
        for i, units_left in enumerate(self.remaining):
            stage = self.running.get(i)
            left[i] = sum(
                max(0, units - (done[i] if stage is not None and stage.kind == k else 0)) * rates[k]
                for k, units in units_left.items()
            )
        return left, done

    def job_eta(self, job: int) -> float:
        with self.lock:
            return self._left()[0][job]

    def study_eta(self) -> float:
        """The work left, shared among the stages running now."""
        with self.lock:
            return sum(self._left()[0].values()) / max(1, len(self.running))

    def line(self) -> str:
        with self.lock:
            if not self.running:
                return ""
            left, done = self._left()
            finished = sum(not any(r.values()) for i, r in enumerate(self.remaining) if i not in self.running)
            trials = self.trials - sum(r.get("trial", 0) for r in self.remaining)
            trials += sum(done[job] for job, stage in self.running.items() if stage.kind == "trial")
            stages = [
                f"{self.labels[job]} {stage.kind} {done[job]}/{stage.units} {UNIT[stage.kind]}, ETA {format_duration(left[job])}"
                for job, stage in sorted(self.running.items())[:SHOWN]
            ]
            more = len(self.running) - SHOWN
            return (
                f"study {self.study}: {finished}/{len(self.labels)} runs done, {trials}/{self.trials} trials; "
                + "; ".join(stages)
                + (f"; {more} more running" if more > 0 else "")
                + f"; study ETA {format_duration(self.study_eta())}"
            )
