"""The study's status line: runs and trials done, the running stages with their ETAs, the study's ETA;
one line per interval off a terminal."""

import io
import time

from morphformer.study.progress import StudyProgress, format_duration

ESTIMATE = {"train": 1.0, "trial": 2.0}  # s per step, per trial


def test_before_anything_ran_the_etas_are_the_estimates_of_what_is_left():
    progress = StudyProgress(
        "s", ["a seed 0", "b seed 0"], [{"train": 100, "trial": 10}, {"train": 50, "trial": 0}], ESTIMATE
    )
    with progress.stage(0, "train", lambda: 0):
        assert (progress.job_eta(0), progress.study_eta()) == (120.0, 170.0)
    progress.finish(0)
    assert (progress.job_eta(0), progress.study_eta()) == (0.0, 50.0)


def test_measured_rates_replace_the_estimate_for_their_kind():
    progress = StudyProgress("s", ["a", "b"], [{"train": 10, "trial": 0}, {"train": 10, "trial": 4}], ESTIMATE)
    with progress.stage(0, "train", lambda: 10):
        time.sleep(0.05)
    assert progress.remaining[0] == {"train": 0, "trial": 0}
    seconds_per_step = progress.measured["train"][0] / 10
    total = progress.study_eta()
    assert abs(total - (10 * seconds_per_step + 4 * 2.0)) < 1e-9  # training measured, trials still estimated


def test_off_a_terminal_it_writes_one_plain_line_per_interval():
    stream = io.StringIO()
    with (
        StudyProgress(
            "droid_variants", ["kt seed 1"], [{"train": 3000, "trial": 900}], ESTIMATE, stream=stream, interval=0.05
        ) as progress,
        progress.stage(0, "train", lambda: 1200),
    ):
        time.sleep(0.2)
    lines = stream.getvalue().splitlines()
    assert lines and "\r" not in stream.getvalue()
    assert lines[0].startswith(
        "study droid_variants: 0/1 runs done, 0/900 trials; kt seed 1 train 1200/3000 steps, ETA "
    )
    assert "; study ETA " in lines[0]


def test_stages_running_at_once_share_the_line_and_the_study_eta():
    progress = StudyProgress(
        "s", ["a", "b", "c", "d"], [{"train": 10, "trial": 4}, {"train": 0, "trial": 4}, {}, {"train": 10}], ESTIMATE
    )
    with (
        progress.stage(0, "train", lambda: 5),
        progress.stage(1, "trial", lambda: 1),
        progress.stage(3, "train", lambda: 0),
    ):
        line = progress.line()
        # c has nothing left: done; the three running stages share the work left
        assert line.startswith("study s: 1/4 runs done, 1/8 trials; a train 5/10 steps, ETA ")
        assert "; b trial 1/4 trials, ETA " in line and "; 1 more running; study ETA " in line
        assert progress.job_eta(1) > 0 and progress.study_eta() < sum(progress.job_eta(i) for i in range(4))


def test_durations_read_in_seconds_minutes_or_hours():
    assert [format_duration(s) for s in (42, 600, 4 * 3600)] == ["42 s", "10 min", "4.0 h"]
