"""EmbodimentBatch padding and `morphformer embodiment show` output."""

import json

import numpy as np
import pytest
import torch

from morphformer.cli import main
from morphformer.embodiment import SPD_UNREACHABLE, EmbodimentBatch, load_embodiment, standardise_descriptors


def test_batch_pads_to_the_largest_embodiment_with_a_joint_mask():
    so101, g1 = load_embodiment("so101"), load_embodiment("g1_dex1")
    batch = EmbodimentBatch.from_embodiments([so101, g1])
    assert batch.max_joints == 16 and batch.names == ("so101", "g1_dex1")
    assert batch.joint_mask.sum(1).tolist() == [6, 16]
    assert batch.adjacency.dtype == torch.bool and batch.spd.dtype == torch.int64
    assert not batch.adjacency[0, 6:].any() and not batch.adjacency[0, :, 6:].any()
    assert (batch.spd[0, 6:] == SPD_UNREACHABLE).all() and (batch.spd[0, :, 6:] == SPD_UNREACHABLE).all()
    np.testing.assert_array_equal(batch.spd[0, :6, :6].numpy(), so101.spd)
    assert (batch.descriptors[0, 6:] == 0).all()
    np.testing.assert_allclose(batch.descriptors[1].numpy(), standardise_descriptors(g1.descriptors), rtol=1e-6)


def test_batch_max_joints_pads_further_and_refuses_too_small():
    panda = load_embodiment("panda")
    assert EmbodimentBatch.from_embodiments([panda], max_joints=20).max_joints == 20
    with pytest.raises(ValueError):
        EmbodimentBatch.from_embodiments([panda], max_joints=4)


def test_standardised_builtin_descriptors_stay_order_one():
    rows = np.concatenate([load_embodiment(n).descriptors for n in ("panda", "so101", "g1_dex1", "ur5e", "iiwa")])
    assert np.abs(standardise_descriptors(rows)).max() < 5


def test_cli_show_json_has_the_contract_keys(capsys):
    assert main(["embodiment", "show", "panda", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"name", "joints", "adjacency", "spd", "descriptors"} <= out.keys()
    assert out["name"] == "panda" and len(out["joints"]) == 8
    np.testing.assert_allclose(
        out["descriptors"][0], [0, 1, 0, 0, 1, -2.9671, 2.9671, 6.90776, 1, 1, 0.1, 10.30895], atol=1e-4
    )


def test_cli_show_prints_table_and_matrices_and_plots(tmp_path, capsys):
    out_png = tmp_path / "g1.png"
    assert (
        main(
            [
                "embodiment",
                "show",
                "g1_dex1",
                "--action-joints",
                "left_elbow_joint,right_elbow_joint",
                "--plot",
                str(out_png),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "left_elbow_joint" in text and "adjacency" in text and "shortest-path" in text
    assert out_png.stat().st_size > 10_000
