"""Training presets: the paper's protocol (Table 3) x its model variants, plus small CPU presets.

`PRESETS` is one flat registry of complete `TrainConfig`s (the model config inside each), and
`get_config(name)` picks one; `load_config` also reads config files and checkpoint folders. A
preset name is `<protocol>/<variant>`, e.g. `droid_apft/kt_mix_film`; `<protocol>` alone is the
baseline. The protocols are data, one row each:

| protocol            | model | fine-tune | bs | H  | steps | data (embodiment: weight)                  |
|---------------------|-------|-----------|----|----|-------|--------------------------------------------|
| droid_apft          | pi05  | AP-FT     | 32 | 16 | 100k  | DROID 1/8 (panda)                          |
| g1_dex1_fullft      | pi05  | Full-FT   | 8  | 32 | 60k   | Unitree G1 Dex1 (g1_dex1)                  |
| droid_so101_apft    | pi05  | AP-FT     | 32 | 16 | 125k  | DROID 1/8 (panda: 8) + leisaac orange (so101: 2) |
| sim_panda           | tiny  | Full-FT   | 32 | 16 | 40k   | our sim, state track: panda's 3 tasks      |
| sim_so101           | tiny  | Full-FT   | 32 | 16 | 40k   | our sim, state track: so101's task         |
| sim_panda_so101     | tiny  | Full-FT   | 32 | 16 | 40k   | our sim, state track: panda's 3 tasks (8) + so101 (2) |
| sim_panda_g1_so101  | tiny  | Full-FT   | 32 | 16 | 40k   | our sim, state track: panda's 3 tasks, g1_dex1's and so101's, one share each |
| sim_g1              | tiny  | Full-FT   | 32 | 16 | 40k   | our sim, state track: g1_dex1's task       |
| sim_base            | tiny  | Full-FT   | 32 | 16 | 160k  | our sim's base corpus: 4 tasks per robot that no study uses (panda, so101, g1_dex1: 4 each) |
| sim_unseen_base     | tiny  | Full-FT   | 32 | 16 | 40k   | sim_base's 12 tasks + 16 training arms' can_in_mug, one share each |
| sim_unseen_held_out | tiny  | Full-FT   | 32 | 16 | 40k   | can_in_mug on ur5e, iiwa and 8 held-out generated arms, one share each |
| sim_unseen_train_arms | tiny | Full-FT  | 32 | 16 | 40k   | can_in_mug on 8 of the base's training arms (the in-distribution reference) |
| sim_*_rgb           | small | Full-FT   | 16 | 16 | 6k    | the same tasks, rgb track (cameras at 64 px) |
| sim_tiny            | tiny  | Full-FT   | 4  | 16 | 20    | panda cube_in_bowl + so101, smoke size     |

The paper presets start from the pi05 base weights (`init_weights`, LeRobot's `lerobot/pi05_base`;
the morphology modules are newly initialised, zero-init as docs/design/morphology.md says); the sim presets
train from scratch and keep an EMA of the weights (decay 0.999), which is what `load_policy`
evaluates. The state-track sim presets are the benchmark's long runs: 40k steps take about 70 min
for one variant on 2 idle cores, and 2 h for two side by side (estimated from the measured step times of
the quickstart, which trains 6000 steps of the same config). The sim presets read the datasets `morphformer collect` writes as
`data/<embodiment>_<task>` (override `--datasets.N.root=...` to point elsewhere): the state track's
with `--obs-mode state`, the rgb track's with `--obs-mode rgb --image-size 64`. The Panda predicts
joint targets relative to its state (`delta`, gripper absolute) at DROID's 15 Hz, the SO-101 and the
G1 absolute joint positions, as their datasets (docs/design/learning.md says why, docs/results.md what each choice measured).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from morphformer.data.dataset import DatasetSpec
from morphformer.data.presets import PI05_SLOTS, droid_so101_mixture, paper_dataset
from morphformer.embodiment.generate import GENERATED_PREFIX, HELD_OUT_ARMS, TRAINING_ARMS, generate_arm
from morphformer.errors import ConfigError
from morphformer.model.configuration import MORPHOLOGY_VARIANTS
from morphformer.model.configuration import get_config as model_config
from morphformer.sim.tasks import BASE_TASKS, TASKS
from morphformer.train.config import CONFIG_FILE, TrainConfig, merged, read_config_file, with_overrides

PALIGEMMA_TOKENIZER = "google/paligemma-3b-pt-224"
PI05_BASE = "lerobot/pi05_base"
# The public datasets, bound to our embodiments with their published schemas (data/presets.py);
# DROID is the paper's 1/8 episode subset.
DROID = paper_dataset("droid")
G1_DEX1 = paper_dataset("g1_dex1")


# What each simulated robot's policy predicts. The Panda: joint position targets relative to the state
# at the chunk's start, gripper absolute (openpi's DeltaActions), at DROID's 15 Hz. DROID's own joint
# velocities imitated worse on this benchmark (docs/design/learning.md); the `droid` preset keeps them.
# The SO-101 and G1: absolute joint positions, as their datasets. The sim rigs' default action modes
# (`morphformer sim list`) record the columns these read.
# The UR5e, the iiwa and the generated arms do the Panda's tasks in its scenes and predict as it does.
SIM_ACTION_SPACE = {"panda": "delta", "so101": "absolute", "g1_dex1": "absolute", "ur5e": "delta", "iiwa": "delta"}
GENERATED_ACTION_SPACE = "delta"


def sim_action_space(embodiment: str) -> str:
    """What a simulated robot's policy predicts: `SIM_ACTION_SPACE`, or the Panda's for a generated arm."""
    return GENERATED_ACTION_SPACE if embodiment.startswith(GENERATED_PREFIX + "_") else SIM_ACTION_SPACE[embodiment]


ENV_STATE_KEY = "observation.environment_state"  # the object's and the target's poses [14]


def sim_dataset(embodiment: str, task: str, weight: float = 1.0, track: str = "state") -> DatasetSpec:
    """The state track reads `data/E_T` (`morphformer collect --embodiment E --task T --obs-mode state
    --out data/E_T`): its environment state. The rgb track reads `data/E_T_rgb` (collected with
    `--obs-mode rgb`): its cameras. Two folders, as a state-mode dataset has no camera columns. Both
    bind the environment state: the rgb track's model uses it only with `localization_dim`, as a
    training target."""
    name = f"{embodiment}_{task}" + ("_rgb" if track == "rgb" else "")
    return DatasetSpec(
        f"local/{name}",
        embodiment,
        root=f"data/{name}",
        weight=weight,
        action_space=sim_action_space(embodiment),
        env_state_key=ENV_STATE_KEY,
    )


def sim_datasets(tasks: tuple[tuple[str, str, float], ...], track: str) -> tuple[DatasetSpec, ...]:
    return tuple(sim_dataset(e, t, w, track) for e, t, w in tasks)


SIM_PANDA_TASKS = ("cube_in_bowl", "can_in_mug", "banana_in_bin")
SIM_PANDA = tuple(("panda", t, 1.0) for t in SIM_PANDA_TASKS)
# Panda : SO-101 = 8 : 2 as in the paper, Panda's share split over its three tasks.
SIM_PANDA_SO101 = tuple(("panda", t, 8 / len(SIM_PANDA_TASKS)) for t in SIM_PANDA_TASKS) + (
    ("so101", "orange_on_plate", 2.0),
)
SIM_SO101 = (("so101", "orange_on_plate", 1.0),)
SIM_G1 = (("g1_dex1", "red_block_in_yellow_box", 1.0),)
# Three robots, each task one share (Panda 3 : G1 1 : SO-101 1): the low-data cross-robot case.
SIM_PANDA_G1_SO101 = SIM_PANDA + SIM_G1 + SIM_SO101
# The benchmark's pi05-base: the tasks no study trains or evaluates on, each robot's share equal. Its
# word tokenizer also covers every other sim task's prompt, which fine-tuning from it then meets.
SIM_BASE = tuple((t.embodiment, t.name, 1.0) for t in BASE_TASKS)
SIM_PROMPTS = tuple(t.instruction for t in TASKS.values())
# The unseen-robot study (study/definitions.py `unseen_robot`): a base on sim_base's corpus plus the
# first 16 training arms, each task one share; the robots held out of it, fine-tuned on jointly; and 8
# of the base's arms, the in-distribution reference. Generated arms go by name (`generated_s{seed}_d{dof}`).
UNSEEN_BASE_ARMS = tuple(generate_arm(seed).name for seed in TRAINING_ARMS[:16])
UNSEEN_HELD_OUT_ROBOTS = ("ur5e", "iiwa", *(generate_arm(seed).name for seed in HELD_OUT_ARMS[:8]))
UNSEEN_TRAIN_ARMS = UNSEEN_BASE_ARMS[:8]
UNSEEN_TASK = "can_in_mug"  # the one task every generated arm does (sim/tasks.py GENERATED_TASKS)


def _on_unseen_task(robots: tuple[str, ...]) -> tuple[tuple[str, str, float], ...]:
    return tuple((robot, UNSEEN_TASK, 1.0) for robot in robots)


_PAPER = dict(
    init_weights=PI05_BASE,
    tokenizer=PALIGEMMA_TOKENIZER,
    image_slots=PI05_SLOTS,
    lr=2.5e-5,
    min_lr=2.5e-6,
    warmup_steps=1000,
    save_interval=5000,
    log_interval=100,
    num_workers=8,
)
# The CPU benchmark trains from scratch (docs/design/learning.md). Its state track reads the robot
# state and the environment state as continuous prefix tokens and no camera; the rgb track reads
# both cameras at 64 px (the objects are more than a few pixels there).
# lr 2e-3 (chosen on the baseline alone): the quickstart's baseline went from 40.5 % Avg SR at 1e-3 to
# 50 % at 2e-3, same data, steps and seeds (docs/results.md, "The policy").
_SIM = dict(finetune="full", lr=2e-3, min_lr=2e-4, warmup_steps=200, ema_decay=0.999, log_interval=50, num_workers=0)
_SIM_STATE = dict(
    _SIM,
    model=model_config("tiny", state_token=True, env_state_dim=14),
    image_slots=(),
    batch_size=32,
    steps=40_000,
    save_interval=5000,
)
# The rgb track starts from a tower pretrained to find the objects in rendered layouts, trains it
# at a 20th of the policy's lr, and co-trains the localisation head (chosen on the baseline alone:
# 5.3 % macro from scratch, 26.7-27.7 % with the tower frozen, 32.0-38.0 % at vision_lr 1e-4;
# docs/results.md, "The image track"). `morphformer pretrain-vision --config <preset>` writes the tower
# to the preset's init_vision path, as `morphformer collect` writes its data/ folders.
_SIM_RGB = dict(
    _SIM,
    model=model_config("small", state_token=True, localization_dim=14),
    vision_lr=1e-4,
    batch_size=16,
    steps=6000,
    save_interval=1500,
)


def _sim_protocols(name: str, tasks) -> dict[str, TrainConfig]:
    return {
        name: TrainConfig(**_SIM_STATE, datasets=sim_datasets(tasks, "state")),
        f"{name}_rgb": TrainConfig(
            **_SIM_RGB, init_vision=f"runs/vision/{name}_rgb.safetensors", datasets=sim_datasets(tasks, "rgb")
        ),
    }


PROTOCOLS: dict[str, TrainConfig] = {
    "droid_apft": TrainConfig(
        **_PAPER,
        finetune="apft",
        batch_size=32,
        steps=100_000,
        model=model_config("pi05", horizon=16),
        datasets=(DROID,),
    ),
    "g1_dex1_fullft": TrainConfig(
        **_PAPER,
        finetune="full",
        batch_size=8,
        steps=60_000,
        model=model_config("pi05", horizon=32),
        datasets=(G1_DEX1,),
    ),
    "droid_so101_apft": TrainConfig(
        **_PAPER,
        finetune="apft",
        batch_size=32,
        steps=125_000,
        model=model_config("pi05", horizon=16),
        datasets=droid_so101_mixture(),
    ),
    **_sim_protocols("sim_panda", SIM_PANDA),
    **_sim_protocols("sim_so101", SIM_SO101),
    **_sim_protocols("sim_panda_so101", SIM_PANDA_SO101),
    **_sim_protocols("sim_g1", SIM_G1),
    **_sim_protocols("sim_panda_g1_so101", SIM_PANDA_G1_SO101),
    "sim_base": TrainConfig(
        **{**_SIM_STATE, "steps": 160_000}, datasets=sim_datasets(SIM_BASE, "state"), prompts=SIM_PROMPTS
    ),
    **{
        name: TrainConfig(**_SIM_STATE, datasets=sim_datasets(tasks, "state"), prompts=SIM_PROMPTS)
        for name, tasks in (
            ("sim_unseen_base", SIM_BASE + _on_unseen_task(UNSEEN_BASE_ARMS)),
            ("sim_unseen_held_out", _on_unseen_task(UNSEEN_HELD_OUT_ROBOTS)),
            ("sim_unseen_train_arms", _on_unseen_task(UNSEEN_TRAIN_ARMS)),
        )
    },
    "sim_tiny": TrainConfig(
        model=model_config("tiny"),
        batch_size=4,
        steps=20,
        lr=1e-3,
        warmup_steps=2,
        save_interval=10,
        log_interval=5,
        num_workers=0,
        datasets=sim_datasets((("panda", "cube_in_bowl", 1.0), ("so101", "orange_on_plate", 1.0)), "rgb"),
    ),
}

PRESETS: dict[str, TrainConfig] = {
    **{name: cfg.replace(name=name) for name, cfg in PROTOCOLS.items()},
    **{
        f"{name}/{variant}": cfg.replace(name=f"{name}/{variant}", model=cfg.model.replace(morphology=morphology))
        for name, cfg in PROTOCOLS.items()
        for variant, morphology in MORPHOLOGY_VARIANTS.items()
    },
}


def get_config(name: str) -> TrainConfig:
    """The preset `name` (`morphformer train --list` lists them)."""
    if name not in PRESETS:
        close = [preset for preset in PRESETS if name in preset][:5]
        hint = f" (did you mean {', '.join(close)}?)" if close else " (`morphformer train --list` shows the presets)"
        raise ConfigError(f"config {name!r}: not a preset name or a file{hint}")
    return PRESETS[name]


def load_config(source: str | Path, overrides: Sequence[str] = ()) -> TrainConfig:
    """A preset name, a .yaml/.yml/.json file (the fields it names over `preset: NAME` or over the
    defaults; a run's config.yaml names them all), a run folder (its config.yaml) or a checkpoint
    folder (the config it was trained with); then command-line `overrides`."""
    from morphformer.train.checkpoint import CONFIG_JSON, saved_config

    path = Path(source)
    if path.is_dir() and (path / CONFIG_FILE).is_file():  # a run folder: its config.yaml
        path = path / CONFIG_FILE
    if str(source) in PRESETS:
        config = PRESETS[str(source)]
    elif path.is_dir() and (path / CONFIG_JSON).is_file():
        config = saved_config(path)
    elif path.is_file():
        data = read_config_file(path)
        try:
            base = (get_config(str(data.pop("preset"))) if "preset" in data else TrainConfig()).to_dict()
        except ConfigError as err:
            raise ConfigError(f"{path}: preset: {err}") from None
        config = TrainConfig.from_dict(merged(base, data), str(path))
    else:
        config = get_config(str(source))  # the error, with close names
    return with_overrides(config, list(overrides)) if overrides else config
