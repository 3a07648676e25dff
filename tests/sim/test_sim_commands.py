"""`morphformer sim list | show | expert`: output, and one-line errors with exit status 2."""

import json

import numpy as np

from morphformer.cli import main
from morphformer.sim.tasks import GENERATED_TASKS, TASKS


def test_sim_list_names_every_pair_with_its_instruction(capsys):
    assert main(["sim", "list"]) == 0
    out = capsys.readouterr().out
    assert "panda/can_in_mug" in out and "'pick up the red block and place it inside the yellow box'" in out
    assert "ur5e/cube_in_bowl" in out and "iiwa/can_in_mug" in out and "generated_*/can_in_mug" in out
    assert len(out.strip().splitlines()) == len(TASKS) + len(GENERATED_TASKS)


def test_sim_show_writes_the_cameras_side_by_side(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "scene.png"
    assert (
        main(["sim", "show", "--embodiment", "so101", "--task", "orange_on_plate", "--size", "32", "--out", str(out)])
        == 0
    )
    image = np.asarray(Image.open(out))
    assert image.shape == (32, 64, 3) and image.std() > 5


def test_sim_expert_json(capsys):
    assert main(["sim", "expert", "--embodiment", "panda", "--task", "cube_in_bowl", "--episodes", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] == 1 and 0.0 <= result["success_rate"] <= 1.0


def test_unknown_pair_is_one_line_and_exit_2(tmp_path, capsys):
    assert (
        main(["sim", "show", "--embodiment", "panda", "--task", "fold_laundry", "--out", str(tmp_path / "x.png")]) == 2
    )
    err = capsys.readouterr().err
    assert err.startswith("error: unknown embodiment/task panda/fold_laundry") and err.count("\n") == 1


def test_unwritable_output_is_exit_2(capsys):
    assert main(["sim", "show", "--embodiment", "panda", "--task", "cube_in_bowl", "--out", "/nonexistent/x.png"]) == 2
    assert "not writable" in capsys.readouterr().err
