"""The "handled" rows of docs/design/robustness.md's table, bad inputs the commands already
answered right, checked here so the table stays true: one error line, exit 2, nothing written in
the working folder."""

import pytest
from robust_helpers import assert_bad_input, run_cli, snapshot

CASES = [
    (["juggle"], "unknown command 'juggle'"),
    (["report", "{w}/nope", "--out", "{w}/out"], "no `morphformer eval` results here"),
    (["embodiment", "show", "panda", "--plot", "{w}/no_dir/x.png"], "does not exist; create it"),
    (["embodiment", "show", "panda", "--action-joints", "panda_joint1,panda_joint1"], "action joints listed twice"),
    (["sim", "show", "--embodiment", "panda", "--task", "cube_in_bowl", "--out", "{w}/x.jpg"], "give a .png file name"),
    (
        ["sim", "show", "--embodiment", "panda", "--task", "juggle", "--out", "{w}/x.png"],
        "unknown embodiment/task panda/juggle",
    ),
    (
        ["sim", "expert", "--embodiment", "panda", "--task", "cube_in_bowl", "--episodes", "0"],
        "--episodes 0: give at least 1",
    ),
    (["eval", "--checkpoint", "{w}", "--task", "cube_in_bowl", "--workers", "0"], "--workers must be >= 1"),
    (["eval", "--checkpoint", "{w}", "--task", "cube_in_bowl", "--replan-steps", "0"], "--replan-steps must be >= 1"),
    (["train", "--config", "sim_tiny", "--episode-fraction", "2"], "episode_fraction must be in (0, 1]"),
    (["train"], "--config is required"),
    (["train", "--config", "{w}/nosuch.yaml"], "not a preset name or a file"),
    (["model", "summary", "--preset", "nope"], "unknown model preset 'nope'"),
    (
        ["collect", "--embodiment", "panda", "--task", "cube_in_bowl", "--episodes", "0", "--out", "{w}/d"],
        "--episodes must be at least 1",
    ),
    (["serve", "--checkpoint", "{w}/nope"], "no checkpoint"),
]


@pytest.mark.parametrize("argv, text", CASES, ids=[" ".join(c[0][:3]) for c in CASES])
def test_handled_bad_input(argv, text, capsys, workdir):
    assert_bad_input(run_cli(capsys, *(a.format(w=workdir) for a in argv)), text)
    assert snapshot(workdir) == {}
