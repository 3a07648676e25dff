"""Progress off a terminal is a line now and then, not a redraw per update."""

import io

from morphformer.progress import progress_bar


def test_a_log_file_gets_a_few_lines_not_one_redraw_per_update():
    log = io.StringIO()
    bar = progress_bar(total=10_000, file=log, desc="steps")
    for _ in range(10_000):
        bar.update(1)
    bar.close()
    assert log.getvalue().count("\r") <= 3  # the first draw and the final one (10,000 updates in well under 30 s)
    assert "10000/10000" in log.getvalue()
