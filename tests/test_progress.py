"""Progress off a terminal is a plain line now and then, not a carriage-return redraw per update."""

import io

import tqdm

from morphformer.progress import LOG_INTERVAL, progress_bar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def run_bar(stream, updates: int = 10_000) -> str:
    bar = progress_bar(total=updates, file=stream, desc="steps")
    for _ in range(updates):
        bar.update(1)
    bar.close()
    return stream.getvalue()


def test_a_log_file_gets_the_first_and_the_last_state_as_lines():
    lines = run_bar(io.StringIO()).split("\n")  # 10,000 updates in well under LOG_INTERVAL
    assert len(lines) == 3 and lines[-1] == ""  # every line ends with a newline
    assert lines[0].startswith("steps:   0%") and lines[1].startswith("steps: 100%") and "10000/10000" in lines[1]
    assert not any("\r" in line or line != line.rstrip() for line in lines)


def test_a_log_file_gets_a_line_every_log_interval(monkeypatch):
    clock = [0.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: clock[0])  # the bars' clock
    monkeypatch.setattr(tqdm.tqdm, "monitor_interval", 0)  # no monitor thread on the real clock
    log = io.StringIO()
    bar = progress_bar(total=1000, file=log, desc="steps")
    for _ in range(1000):  # 1000 updates 1 s apart
        clock[0] += 1.0
        bar.update(1)
    bar.close()
    lines = log.getvalue().splitlines()
    assert abs(len(lines) - 1000 / LOG_INTERVAL) <= 2 and "\r" not in log.getvalue()
    assert "1000/1000" in lines[-1]


def test_a_terminal_still_gets_redraws_in_place():
    out = run_bar(Terminal(), updates=3)
    assert out.count("\r") >= 2 and out.endswith("\n")
