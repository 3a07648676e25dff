"""Presets are the paper's protocol x variants; configs load from presets/files with key=value overrides."""

import json

import pytest

from morphformer.errors import ConfigError
from morphformer.model.configuration import MORPHOLOGY_VARIANTS
from morphformer.train.config import TrainConfig, load_config
from morphformer.train.presets import PRESETS
from morphformer.train.trainer import lr_factor


@pytest.mark.parametrize(
    "protocol, finetune, batch_size, horizon, steps",
    [("droid_apft", "apft", 32, 16, 100_000), ("g1_dex1_fullft", "full", 8, 32, 60_000), ("droid_so101_apft", "apft", 32, 16, 125_000)],
)
def test_paper_protocols(protocol, finetune, batch_size, horizon, steps):
    for variant in MORPHOLOGY_VARIANTS:
        cfg = PRESETS[f"{protocol}/{variant}"]
        assert (cfg.finetune, cfg.batch_size, cfg.model_config().horizon, cfg.steps) == (finetune, batch_size, horizon, steps)
        assert cfg.variant == variant and cfg.model == "pi05"


def test_droid_so101_mixture_is_eight_to_two():
    assert [(d.embodiment, d.weight) for d in PRESETS["droid_so101_apft/kt_mix_film"].datasets] == [("panda", 8.0), ("so101", 2.0)]


def test_overrides_reach_nested_fields():
    cfg = load_config("sim_panda_so101/kt_mix_film", ["steps=10", "lr=5e-4", "model_overrides.horizon=32", "datasets.1.root=/x"])
    assert (cfg.steps, cfg.lr, cfg.model_config().horizon, cfg.datasets[1].root) == (10, 5e-4, 32, "/x")
    with pytest.raises(ConfigError, match="unknown field 'stepz'"):
        load_config("sim_panda", ["stepz=3"])
    with pytest.raises(ConfigError, match="key=value"):
        load_config("sim_panda", ["steps"])


def test_morphology_ablations_are_overrides():
    cfg = load_config("droid_apft/kt_mix_film", ["morphology_overrides.chunks=4", "morphology_overrides.aux_tokens=2"])
    morphology = cfg.model_config().morphology
    assert (morphology.chunks, morphology.aux_tokens, morphology.topology, morphology.film) == (4, 2, "mix", True)
    with pytest.raises(ConfigError, match="morphology_overrides"):
        load_config("droid_apft/kt", ["morphology_overrides.no_such=1"]).model_config()
    with pytest.raises(ConfigError, match="divisible"):
        load_config("droid_apft/kt", ["morphology_overrides.chunks=16", "model_overrides.horizon=8"]).model_config()


def test_config_file_round_trips(tmp_path):
    cfg = PRESETS["droid_apft/kt"].replace(steps=7)
    path = tmp_path / "cfg.json"
    path.write_text(json.dumps(cfg.to_dict()))
    assert load_config(str(path)) == cfg
    with pytest.raises(ConfigError, match="not a preset name or a file"):
        load_config("droid_aptf")


def test_yaml_numbers_take_the_field_type(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("preset: sim_tiny\nlr: 3e-4\nsteps: 1e3\nema_decay: 0.99\n")  # PyYAML reads 3e-4 as a string
    cfg = load_config(str(path))
    assert (cfg.lr, cfg.steps, cfg.ema_decay) == (3e-4, 1000, 0.99) and isinstance(cfg.steps, int)
    with pytest.raises(ConfigError, match="steps: expected an integer"):
        load_config("sim_tiny", ["steps=1.5"])


def test_invalid_values_are_config_errors():
    with pytest.raises(ConfigError, match="finetune"):
        TrainConfig(finetune="lora")
    with pytest.raises(ConfigError, match="warmup_steps"):
        TrainConfig(warmup_steps=-1)


def test_schedule_warms_up_then_decays_to_min_lr():
    cfg = TrainConfig(steps=100, warmup_steps=10, lr=1e-3, min_lr=1e-4)
    factors = [lr_factor(s, cfg) for s in range(101)]
    assert factors[0] < factors[5] < factors[9] < factors[10] == 1.0
    assert all(a >= b for a, b in zip(factors[10:], factors[11:]))
    assert factors[100] == pytest.approx(0.1)
    short = TrainConfig(steps=5, warmup_steps=100)  # a short run of a long preset still warms up and ends
    assert lr_factor(4, short) < 1.0


def test_cli_overrides_may_surround_the_flags():
    import argparse

    from morphformer.train.commands import add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--config", "sim_tiny", "steps=3", "--output", "out", "--resume", "lr=0.1"])
    assert (args.overrides, args.output, args.resume) == (["steps=3", "lr=0.1"], "out", True)


def test_episode_fraction_flag_restricts_every_dataset():
    from morphformer.errors import ConfigError
    from morphformer.train.commands import with_episode_fraction
    from morphformer.train.presets import PRESETS

    config = with_episode_fraction(PRESETS["droid_so101_apft"], 0.25)
    assert [d.episode_fraction for d in config.datasets] == [0.25, 0.25]
    with pytest.raises(ConfigError, match="episode_fraction"):
        with_episode_fraction(config, 0.0)
