"""The checkpoint validator (train/checkpoint_check.py): every file of a checkpoint is checked
before use; a bad one is a CheckpointError naming the checkpoint and the file, one line and exit 2
from the CLI, with nothing written. The cases of issue 33 (docs/design/robustness.md, 80-96)."""

import json
from collections.abc import Callable
from pathlib import Path

import pytest
import torch
from robust_helpers import assert_bad_input, copy_run, resume, run_cli, snapshot
from safetensors.torch import load_file, save_file

from morphformer.errors import CheckpointError, TrainingDivergedError
from morphformer.policy import load_policy
from morphformer.train import checkpoint as ckpt
from morphformer.train import checkpoint_check
from morphformer.train.checkpoint_check import validate_checkpoint
from morphformer.train.state_io import load_state, save_state


def edit_json(step: Path, name: str, change: Callable[[dict], object]) -> None:
    data = json.loads((step / name).read_text())
    (step / name).write_text(json.dumps(change(data)))


def edit_tensors(step: Path, name: str, change: Callable[[str, torch.Tensor], torch.Tensor]) -> None:
    tensors = load_file(str(step / name))
    save_file({k: change(k, v).contiguous() for k, v in tensors.items()}, str(step / name))


def edit_state(step: Path, name: str, change: Callable[[dict], dict]) -> None:
    save_state(change(load_state(step / name)), step / name)


def nan_moments(state: dict) -> dict:
    for moments in state["optimizer"]["state"].values():
        moments["exp_avg"] = torch.full_like(moments["exp_avg"], float("nan"))
    return state


def wrong_moment_shape(state: dict) -> dict:
    first = state["optimizer"]["state"][0]
    first["exp_avg"] = torch.zeros(first["exp_avg"].numel() + 1)
    return state


def set_model(data: dict, **fields) -> dict:
    data["train"]["model"].update(fields)
    return data


def set_vlm(data: dict, **fields) -> dict:
    data["train"]["model"]["vlm"].update(fields)
    return data


def first_stats(data: dict) -> dict:
    return next(iter(data.values()))


def nan_q01(data: dict) -> dict:
    first_stats(data)["state"]["q01"][0] = float("nan")
    return data


def crossed_quantiles(data: dict) -> dict:
    stats = first_stats(data)["action"]
    stats["q01"][0], stats["q99"][0] = 1.0, -1.0
    return data


def symlinked_weights(step: Path) -> None:
    target = step.parent / "elsewhere.safetensors"
    (step / "model.safetensors").rename(target)
    (step / "model.safetensors").symlink_to(target)


# (name, damage to the step folder, the file the error names, a text of the error, used by --resume only)
CASES = [
    ("empty_optimizer", lambda s: edit_state(s, "training_state.safetensors", lambda t: {**t, "optimizer": {}}), "training_state.safetensors", "no 'state' and 'param_groups'", True),
    ("moment_shape", lambda s: edit_state(s, "training_state.safetensors", wrong_moment_shape), "training_state.safetensors", "exp_avg has shape", True),
    ("nan_moments", lambda s: edit_state(s, "training_state.safetensors", nan_moments), "training_state.safetensors", "exp_avg holds NaN or inf", True),
    ("float_rng", lambda s: edit_state(s, "rng_state_0.safetensors", lambda r: {**r, "torch": r["torch"].float()}), "rng_state_0.safetensors", "must be uint8 tensors", True),
    ("nan_ema", lambda s: edit_tensors(s, "ema.safetensors", lambda k, v: torch.full_like(v, float("nan"))), "ema.safetensors", "tensors hold NaN or inf", False),
    ("inf_weight", lambda s: edit_tensors(s, "model.safetensors", lambda k, v: v.clone().fill_(float("inf")) if k.endswith("bias") else v), "model.safetensors", "tensors hold NaN or inf", False),
    ("weight_shape", lambda s: edit_tensors(s, "model.safetensors", lambda k, v: v.reshape(-1) if v.dim() == 2 else v), "model.safetensors", "has shape", False),
    ("nan_stats", lambda s: edit_json(s, "norm_stats.json", nan_q01), "norm_stats.json", "not a finite number within", False),
    ("crossed_quantiles", lambda s: edit_json(s, "norm_stats.json", crossed_quantiles), "norm_stats.json", "q01 1 > q99 -1", False),
    ("stats_list", lambda s: edit_json(s, "norm_stats.json", lambda d: [d]), "norm_stats.json", "expected a mapping", False),
    ("huge_horizon", lambda s: edit_json(s, "config.json", lambda d: set_model(d, horizon=10**30)), "config.json", "model.horizon=1e+30", False),
    ("huge_mlp", lambda s: edit_json(s, "config.json", lambda d: set_vlm(d, mlp_dim=2**20, width=2**20)), "config.json", "parameters, more than", False),
    ("step_text", lambda s: edit_json(s, "config.json", lambda d: {**d, "step": "abc"}), "config.json", "step 'abc' is not an integer", False),
    ("step_beyond_run", lambda s: edit_json(s, "config.json", lambda d: {**d, "step": 10**9}), "config.json", "is not an integer in [0, 2]", False),
    ("tokenizer_vocab", lambda s: edit_json(s, "tokenizer.json", lambda d: {**d, "vocab": ["a", "a"]}), "tokenizer.json", "distinct strings", False),
    ("tokenizer_path", lambda s: edit_json(s, "tokenizer.json", lambda d: {"kind": "sentencepiece", "model_file": "/etc/passwd"}), "tokenizer.json", "needs its tokenizer.model", False),
    ("symlink", symlinked_weights, "model.safetensors", "is a symlink", False),
]  # fmt: skip


@pytest.mark.parametrize(("damage", "name", "text", "resume_only"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_damaged_checkpoint_file_is_refused_naming_it(damage, name, text, resume_only, run, tmp_path):
    step = ckpt.list_checkpoints(copy_run(run, tmp_path))[-1]
    validate_checkpoint(step, rank=0)  # the copy is whole
    damage(step)
    with pytest.raises(CheckpointError) as caught:
        validate_checkpoint(step, rank=0)
    message = str(caught.value)
    assert f"{step / name}:" in message and text in message and "\n" not in message, message
    if resume_only:
        load_policy(step)  # inference reads no training state
    else:
        with pytest.raises(CheckpointError, match=text.replace("[", r"\[").replace("+", r"\+")):
            load_policy(step)


@pytest.mark.parametrize("case", ["nan_moments", "step_text", "nan_ema"])
def test_resume_from_a_damaged_checkpoint_is_one_line_and_writes_nothing(case, run, tmp_path, capsys):
    _, damage, name, text, _ = next(c for c in CASES if c[0] == case)
    folder = copy_run(run, tmp_path)
    damage(ckpt.list_checkpoints(folder)[-1])
    before = snapshot(folder)
    assert_bad_input(resume(capsys, run, folder), name, text)
    assert snapshot(folder) == before  # no config.yaml, metrics or tensorboard rewritten, no checkpoint


@pytest.mark.parametrize("case", ["nan_ema", "crossed_quantiles", "step_text"])
def test_eval_of_a_damaged_checkpoint_is_one_line_before_anything_runs(case, run, tmp_path, capsys):
    _, damage, name, text, _ = next(c for c in CASES if c[0] == case)
    step = ckpt.list_checkpoints(copy_run(run, tmp_path))[-1]
    damage(step)
    before = snapshot(tmp_path)
    assert_bad_input(
        run_cli(capsys, "eval", "--checkpoint", step, "--task", "cube_in_bowl", "--trials", "1"), name, text
    )
    assert snapshot(tmp_path) == before


def test_a_file_over_its_size_cap_is_refused_unread(run, tmp_path, monkeypatch):
    step = ckpt.list_checkpoints(copy_run(run, tmp_path))[-1]
    monkeypatch.setattr(checkpoint_check, "MAX_JSON_BYTES", (step / "config.json").stat().st_size - 1)
    with pytest.raises(CheckpointError, match=r"config\.json: is [\d,]+ bytes, more than the [\d,]+ this"):
        validate_checkpoint(step)


def test_a_diverged_update_is_never_saved(run, tmp_path, monkeypatch):
    """An update that leaves a weight NaN (here forced: the loss before it was finite, so the batch
    check cannot see it; the weight and its EMA turn NaN): the trainer stops, saying why, and writes no checkpoint."""
    from morphformer.train.presets import load_config
    from morphformer.train.trainer import train

    class PoisonedAdamW(torch.optim.AdamW):
        def step(self, closure=None):
            super().step(closure)
            with torch.no_grad():
                self.param_groups[0]["params"][0].fill_(float("nan"))

    monkeypatch.setattr(torch.optim, "AdamW", PoisonedAdamW)
    config = load_config(str(run / "c.yaml"), [f"--output_dir={tmp_path / 'run'}", "--steps=1"])
    with pytest.raises(
        TrainingDivergedError,
        match=r"step 1: 2 weight tensors hold NaN or inf \(first vision\.patch_embedding\.weight\), not saved",
    ):
        train(config, show_progress=False)
    assert ckpt.list_checkpoints(tmp_path / "run") == []
