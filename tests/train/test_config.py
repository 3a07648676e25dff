"""Presets are the paper's protocol x variants, complete configs; configs load from presets/files with --field=value overrides."""

import itertools
import json
from pathlib import Path

import pytest

from morphformer.errors import ConfigError
from morphformer.model.configuration import MORPHOLOGY_VARIANTS, size_of, variant_of
from morphformer.train.config import TrainConfig
from morphformer.train.presets import PRESETS, load_config
from morphformer.train.trainer import lr_factor


@pytest.mark.parametrize(
    "protocol, finetune, batch_size, horizon, steps",
    [
        ("droid_apft", "apft", 32, 16, 100_000),
        ("g1_dex1_fullft", "full", 8, 32, 60_000),
        ("droid_so101_apft", "apft", 32, 16, 125_000),
    ],
)
def test_paper_protocols(protocol, finetune, batch_size, horizon, steps):
    for variant in MORPHOLOGY_VARIANTS:
        cfg = PRESETS[f"{protocol}/{variant}"]
        assert (cfg.finetune, cfg.batch_size, cfg.model.horizon, cfg.steps) == (finetune, batch_size, horizon, steps)
        assert variant_of(cfg.model.morphology) == variant and size_of(cfg.model) == "pi05"


def test_droid_so101_mixture_is_eight_to_two():
    assert [(d.embodiment, d.weight) for d in PRESETS["droid_so101_apft/kt_mix_film"].datasets] == [
        ("panda", 8.0),
        ("so101", 2.0),
    ]


def test_every_preset_is_a_complete_config():
    """The registry holds the model itself: size and variant are in the config, not looked up by name."""
    for name, cfg in PRESETS.items():
        assert cfg.name == name and TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
        _, _, variant = name.partition("/")
        assert variant_of(cfg.model.morphology) == (variant or "baseline")
    assert PRESETS["sim_panda"].model.env_state_dim == 14 and size_of(PRESETS["sim_panda_rgb"].model) == "small"
    # the rgb track: a pretrained tower trained on at its own lr, localisation co-trained
    rgb = PRESETS["sim_panda_so101_rgb/kt_mix_film"]
    assert rgb.init_vision == "runs/vision/sim_panda_so101_rgb.safetensors" and not rgb.freeze_vision
    assert rgb.vision_lr == 1e-4 < rgb.lr and rgb.model.localization_dim == 14
    assert PRESETS["sim_panda_so101"].vision_lr is None


def test_overrides_reach_nested_fields():
    cfg = load_config(
        "sim_panda_so101/kt_mix_film", ["--steps=10", "--lr=5e-4", "--model.horizon=32", "--datasets.1.root=/x"]
    )
    assert (cfg.steps, cfg.lr, cfg.model.horizon, cfg.datasets[1].root) == (10, 5e-4, 32, "/x")
    same = load_config(
        "sim_panda_so101/kt_mix_film", ["--steps", "10", "lr=5e-4", "model.horizon=32", "--datasets.1.root", "/x"]
    )
    assert same == cfg  # `--key value` and `key=value` are the same overrides
    with pytest.raises(ConfigError, match="`stepz` are not valid for TrainConfig"):
        load_config("sim_panda", ["--stepz=3"])
    with pytest.raises(ConfigError, match="expected --key=value"):
        load_config("sim_panda", ["steps"])


def test_morphology_ablations_are_overrides():
    cfg = load_config("droid_apft/kt_mix_film", ["--model.morphology.chunks=4", "--model.morphology.aux_tokens=2"])
    morphology = cfg.model.morphology
    assert (morphology.chunks, morphology.aux_tokens, morphology.topology, morphology.film) == (4, 2, "mix", True)
    assert (
        load_config("sim_panda_so101/kt_mix_film", ["--model.morphology.topology=soft"]).model.morphology.topology
        == "soft"
    )
    with pytest.raises(
        ConfigError, match=r"model\.morphology: The fields `no_such` are not valid for MorphologyConfig"
    ):
        load_config("droid_apft/kt", ["--model.morphology.no_such=1"])
    with pytest.raises(ConfigError, match="divisible"):
        load_config("droid_apft/kt", ["--model.morphology.chunks=16", "--model.horizon=8"])


def test_old_format_fields_say_what_replaced_them(tmp_path):
    path = tmp_path / "old.yaml"
    path.write_text("preset: sim_tiny\nvariant: kt_mix_film\nmodel_overrides: {horizon: 32}\n")
    with pytest.raises(ConfigError, match=r"model_overrides, variant is the old config format.*model: \{horizon: 32"):
        load_config(str(path))
    with pytest.raises(ConfigError, match="old config format"):
        load_config("sim_tiny", ["morphology_overrides.chunks=4"])


def test_config_file_round_trips(tmp_path):
    cfg = PRESETS["droid_apft/kt"].replace(steps=7)
    path = tmp_path / "cfg.json"
    path.write_text(json.dumps(cfg.to_dict()))
    assert load_config(str(path)) == cfg
    with pytest.raises(ConfigError, match="not a preset name or a file"):
        load_config("droid_aptf")


def test_written_config_file_is_complete_and_rereads_equal(tmp_path):
    """The run folder's config.yaml: the whole config (model included), readable, and what it reloads to."""
    from morphformer.train.config import write_config_file

    cfg = load_config("sim_panda_so101/kt_mix_film", ["--model.morphology.chunks=4", "--steps=10"])
    write_config_file(cfg, tmp_path / "config.yaml")
    text = (tmp_path / "config.yaml").read_text()
    assert "preset" not in text and "  morphology:\n    kinematic_tokens: true" in text and "chunks: 4" in text
    assert load_config(str(tmp_path / "config.yaml")) == cfg


def test_yaml_numbers_take_the_field_type(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(
        "preset: sim_tiny\nlr: 3e-4\nsteps: 1000\nema_decay: 0.99\nmodel: {horizon: 8}\n"
    )  # PyYAML reads 3e-4 as a string
    cfg = load_config(str(path))
    assert (cfg.lr, cfg.steps, cfg.ema_decay, cfg.model.horizon) == (3e-4, 1000, 0.99, 8) and isinstance(cfg.steps, int)
    assert cfg.model.vision == PRESETS["sim_tiny"].model.vision  # a mapping in a file changes only the fields it names
    with pytest.raises(ConfigError, match=r"steps: Couldn't parse '1\.5' into an int"):
        load_config("sim_tiny", ["--steps=1.5"])


def test_invalid_values_are_config_errors():
    with pytest.raises(ConfigError, match="finetune"):
        TrainConfig(finetune="lora")
    with pytest.raises(ConfigError, match="warmup_steps"):
        TrainConfig(warmup_steps=-1)


def test_zero_steps_are_for_a_run_from_init_weights_only():
    with pytest.raises(ConfigError, match=r"steps must be >= 1, got 0 \(0 only with init_weights"):
        TrainConfig(steps=0)
    assert TrainConfig(steps=0, init_weights="runs/base").steps == 0  # the base saved untrained (zero-shot)


def test_schedule_warms_up_then_decays_to_min_lr():
    cfg = TrainConfig(steps=100, warmup_steps=10, lr=1e-3, min_lr=1e-4)
    factors = [lr_factor(s, cfg) for s in range(101)]
    assert factors[0] < factors[5] < factors[9] < factors[10] == 1.0
    assert all(a >= b for a, b in itertools.pairwise(factors[10:]))
    assert factors[100] == pytest.approx(0.1)
    short = TrainConfig(steps=5, warmup_steps=100)  # a short run of a long preset still warms up and ends
    assert lr_factor(4, short) < 1.0


def test_cli_overrides_may_surround_the_flags():
    import argparse

    from morphformer.train.commands import add_arguments, parse_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parse_args(
        parser, ["--config", "sim_tiny", "--steps=3", "--output", "out", "--resume", "lr=0.1", "--output_dir", "x"]
    )
    assert (args.overrides, args.output, args.resume) == (["--steps=3", "lr=0.1", "--output_dir", "x"], "out", True)


def test_episode_fraction_flag_restricts_every_dataset():
    from morphformer.errors import ConfigError
    from morphformer.train.commands import with_episode_fraction
    from morphformer.train.presets import PRESETS

    config = with_episode_fraction(PRESETS["droid_so101_apft"], 0.25)
    assert [d.episode_fraction for d in config.datasets] == [0.25, 0.25]
    with pytest.raises(ConfigError, match="episode_fraction"):
        with_episode_fraction(config, 0.0)


def test_single_robot_presets_take_their_robots_rows_of_the_mixture():
    """sim_panda and sim_so101 train like the 8:2 mixture, on its datasets of one robot, each at weight 1."""
    mixture = PRESETS["sim_panda_so101/kt_mix_film"]
    for protocol, robot in (("sim_panda", "panda"), ("sim_so101", "so101")):
        for variant in MORPHOLOGY_VARIANTS:
            cfg = PRESETS[f"{protocol}/{variant}"]
            assert variant_of(cfg.model.morphology) == variant
            assert cfg.replace(name="x", datasets=(), model=mixture.model) == mixture.replace(name="x", datasets=())
        bound = [(d.root, d.action_space, d.env_state_key) for d in PRESETS[protocol].datasets]
        assert bound == [(d.root, d.action_space, d.env_state_key) for d in mixture.datasets if d.embodiment == robot]
        assert {d.weight for d in PRESETS[protocol].datasets} == {1.0}
    assert [d.root for d in PRESETS["sim_so101_rgb"].datasets] == ["data/so101_orange_on_plate_rgb"]


def test_list_marks_what_the_quickstart_trains_shorter():
    from morphformer import quickstart
    from morphformer.train.commands import preset_table

    lines = preset_table()
    assert len(lines) == len(PRESETS) + 1 and lines[-1].startswith("steps: what `morphformer train --config NAME` runs")
    rows = {line.split()[0]: line for line in lines[:-1]}
    mark = f"[quickstart: {quickstart.FULL.train_steps} steps]"
    assert "40000 steps" in rows["sim_panda_so101/kt_mix_film"] and rows["sim_panda_so101/kt_mix_film"].endswith(mark)
    assert rows["sim_panda_so101/baseline"].endswith(mark) and mark not in rows["sim_panda_so101/kt"]
    assert mark not in rows["sim_panda/baseline"] and "so101:1 (1 datasets)" in rows["sim_so101/baseline"]


# Fields a config file may set to its own site's values and still be "the preset": paths, not training choices.
SITE_FIELDS = {"tokenizer", "init_weights", "init_vision", "output_dir"}


@pytest.mark.parametrize("path", sorted(Path(__file__).parents[2].joinpath("configs").glob("*.yaml")), ids=str)
def test_config_files_load_and_agree_with_the_preset_they_name(path):
    from morphformer.train.config import read_config_file

    config = load_config(str(path))
    preset = read_config_file(path).get("preset")
    if preset is not None:
        mine, theirs = config.to_dict(), PRESETS[preset].to_dict()
        assert {k for k in mine if mine[k] != theirs[k]} <= SITE_FIELDS


def test_config_page_shows_the_real_list_output():
    from morphformer.train.commands import preset_table

    page = Path(__file__).parents[2].joinpath("docs/design/config.md").read_text().splitlines()
    start = next(i for i, line in enumerate(page) if line.startswith("$ morphformer train --list"))
    shown = page[start + 1 : page.index("```", start)]
    assert shown and set(shown) <= set(preset_table())
