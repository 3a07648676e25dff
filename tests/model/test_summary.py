"""`morphformer model summary|mask`: the paper's parameter counts, exactly; the mask picture."""

import json

import numpy as np
from matplotlib.figure import Figure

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
    assert (
        main(["model", "mask", "--preset", "tiny", "--embodiment", "panda", "--mask", "mix", "--plot", str(out)]) == 0
    )
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_plot_attention_mask_draws_each_distinct_layer_mask_and_its_joint_block(tmp_path, monkeypatch):
    figures = []  # the figures the plots save, kept to read what they show
    save = Figure.savefig
    monkeypatch.setattr(
        Figure, "savefig", lambda fig, *args, **kwargs: (figures.append(fig), save(fig, *args, **kwargs))[1]
    )
    contact = ContactParams(1.0, 0.1, 0.0, 3e4, 1e3, True, "default")
    joints = tuple(
        Joint(f"j{i}", "revolute", (0.0, 0.0, 1.0), -1.0, 1.0, f"l{i}", f"l{i + 1}", contact) for i in range(3)
    )
    spd = np.abs(np.arange(3)[:, None] - np.arange(3)[None, :])
    chain = Embodiment("chain3", joints, spd <= 1, spd, np.zeros((3, 12)))  # j0 - j1 - j2
    plot_attention_mask(get_config("tiny", "kt_mix_film_akt"), chain, tmp_path / "mask.png")
    plot_attention_mask(get_config("tiny"), chain, tmp_path / "vanilla.png")  # no kinematic tokens: base mask only
    assert (tmp_path / "mask.png").read_bytes()[:4] == (tmp_path / "vanilla.png").read_bytes()[:4] == b"\x89PNG"
    mix, vanilla = (
        [(ax.get_title(), np.asarray(ax.images[0].get_array())) for ax in fig.axes if ax.images] for fig in figures
    )

    prefix, actions = 16 + 64, 16  # tiny: one 4x4-patch image and a 64-token prompt; horizon 16
    whole, joint_blocks = mix[:2], [image for _, image in mix[2:]]
    assert [title for title, _ in whole] == ["mix: layers 0, 2", "mix: layers 1, 3"]  # Mix-Mask: two layer types
    for _, keys in whole:
        assert keys.shape == (prefix + actions + 3 * 2,) * 2  # two kinematic tokens per joint (KT + one AKT)
        assert not keys[:prefix, prefix:].any() and keys[prefix : prefix + actions].all()
    hard, open_ = (np.isnan(block) for block in joint_blocks)  # NaN: a blocked joint pair
    assert np.array_equal(hard, spd > 1) and not open_.any()

    ((title, keys),) = vanilla
    assert title == "none: layers 0-3" and keys.shape == (prefix + actions,) * 2
    assert not keys[:prefix, prefix:].any() and keys[prefix:].all()
