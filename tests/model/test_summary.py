"""`morphformer model summary|mask`: the paper's parameter counts, exactly; the mask picture."""

import json

import numpy as np

from morphformer.cli import main
from morphformer.embodiment.core import ContactParams, Embodiment, Joint
from morphformer.model import get_config
from morphformer.model.commands import parameter_summary, plot_attention_mask


def test_full_size_pi05_has_the_papers_parameter_counts(capsys):
    assert main(["model", "summary", "--preset", "pi05", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["vlm_params"] == 2_923_335_408
    assert summary["action_params"] == 430_098_464
    assert summary["morphology_params"] == {}


def test_morphology_parameters_are_counted_per_module_and_leave_the_base_counts_unchanged():
    base = parameter_summary(get_config("pi05"))
    morph = parameter_summary(get_config("pi05", "kt_mix_film_akt"))
    assert (morph["vlm_params"], morph["action_params"]) == (base["vlm_params"], base["action_params"])
    width = 1024
    # Linear(G=1 -> d) per encoder (KT + one AKT), FiLM Linear(12 -> 2d); both with bias
    assert morph["morphology_params"]["film"] == 12 * 2 * width + 2 * width
    assert sum(morph["morphology_params"].values()) == morph["total_params"] - base["total_params"] > 0


def test_unknown_preset_is_a_one_line_error(capsys):
    assert main(["model", "summary", "--preset", "huge"]) == 2
    assert "unknown model preset 'huge'" in capsys.readouterr().err


def test_mask_command_writes_the_picture(tmp_path):
    out = tmp_path / "mask.png"
    assert main(["model", "mask", "--preset", "tiny", "--embodiment", "panda", "--mask", "mix", "--plot", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_plot_attention_mask_writes_an_image(tmp_path):
    contact = ContactParams(1.0, 0.1, 0.0, 3e4, 1e3, True, "default")
    joints = tuple(Joint(f"j{i}", "revolute", (0.0, 0.0, 1.0), -1.0, 1.0, f"l{i}", f"l{i + 1}", contact) for i in range(3))
    spd = np.abs(np.arange(3)[:, None] - np.arange(3)[None, :])
    chain = Embodiment("chain3", joints, spd <= 1, spd, np.zeros((3, 12)))
    plot_attention_mask(get_config("tiny", "kt_mix_film_akt"), chain, tmp_path / "mask.png")
    plot_attention_mask(get_config("tiny"), chain, tmp_path / "vanilla.png")  # no kinematic tokens: base mask only
    assert (tmp_path / "mask.png").stat().st_size > 1000 and (tmp_path / "vanilla.png").stat().st_size > 1000
