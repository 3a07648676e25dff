"""AP-FT trains the action policy and morphology modules; the VLM (SigLIP + projector + Gemma) stays frozen."""

import pytest
import torch
from safetensors.torch import load_file, save_file
from train_helpers import write_config

from morphformer.embodiment.core import EmbodimentBatch
from morphformer.errors import CheckpointError, ConfigError
from morphformer.model import Observation, Pi05Policy
from morphformer.train.config import TrainConfig
from morphformer.train.presets import load_config
from morphformer.train.trainer import frozen_modules, train


def test_apft_freezes_exactly_the_vlm(tmp_path, datasets):
    config = load_config(
        str(
            write_config(
                tmp_path / "c.yaml",
                datasets,
                preset="sim_tiny/kt_mix_film",
                steps=2,
                save_interval=2,
                warmup_steps=0,
                lr=1e-2,
            )
        ),
        ["--finetune=apft", f"--output_dir={tmp_path / 'run'}"],
    )
    final = train(config, show_progress=False)
    torch.manual_seed(config.seed)  # the trainer's initial weights
    initial = Pi05Policy(config.model).state_dict()
    trained = load_file(str(final / "model.safetensors"))
    frozen_prefixes = ("vision.", "projector.", "vlm.")
    changed = {k for k in trained if not torch.equal(trained[k], initial[k])}
    assert not {k for k in changed if k.startswith(frozen_prefixes)}
    assert any(k.startswith("expert.") for k in changed) and any(k.startswith("action_in_proj") for k in changed)
    assert any(k.startswith("time_mlp_in") for k in changed) and any(k.startswith("morphology.") for k in changed)


def test_full_finetune_freezes_nothing():
    policy = Pi05Policy(load_config("sim_tiny").model)
    assert frozen_modules(policy, "full") == []
    frozen = {id(p) for m in frozen_modules(policy, "apft") for p in m.parameters()}
    vlm_share = sum(p.numel() for p in policy.parameters() if id(p) in frozen) / sum(
        p.numel() for p in policy.parameters()
    )
    assert 0.3 < vlm_share < 1.0


def test_init_weights_start_a_fresh_run_from_pretrained_weights(tmp_path, datasets):
    """Weights in our own layout pass the key map too; the frozen VLM must come out exactly as loaded."""
    base = train(
        load_config(
            str(write_config(tmp_path / "a.yaml", datasets, steps=1, save_interval=1, warmup_steps=0)),
            [f"--output_dir={tmp_path / 'base'}", "--seed=5"],
        ),
        show_progress=False,
    )
    config = load_config(
        str(write_config(tmp_path / "b.yaml", datasets, steps=1, save_interval=1, warmup_steps=0)),
        ["--finetune=apft", f"--init_weights={base / 'model.safetensors'}", f"--output_dir={tmp_path / 'run'}"],
    )
    final = load_file(str(train(config, show_progress=False) / "model.safetensors"))
    pretrained = load_file(str(base / "model.safetensors"))
    assert all(torch.equal(final[k], pretrained[k]) for k in pretrained if k.startswith("vlm."))


def test_bf16_autocast_trains_and_saves_float32_weights(tmp_path, datasets):
    """The GPU precision path (bf16 autocast, fp32 master weights), exercised with CPU autocast."""
    import json

    config = load_config(
        str(
            write_config(
                tmp_path / "c.yaml", datasets, preset="sim_tiny/kt_mix_film", steps=2, save_interval=2, warmup_steps=0
            )
        ),
        ["--mixed_precision=bf16", f"--output_dir={tmp_path / 'run'}"],
    )
    final = train(config, show_progress=False)
    weights = load_file(str(final / "model.safetensors"))
    assert all(w.dtype == torch.float32 for w in weights.values())
    losses = [json.loads(line)["loss"] for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert len(losses) == 2 and all(0 < loss < 100 for loss in losses)


def test_apft_split_of_the_full_model_is_the_papers():
    """Paper appendix: AP-FT freezes exactly 2,923,335,408 VLM parameters and trains 430,098,464."""
    config = load_config("droid_apft/baseline").model
    with torch.device("meta"):
        policy = Pi05Policy(config)
    frozen = {id(p) for m in frozen_modules(policy, "apft") for p in m.parameters()}
    assert sum(p.numel() for p in policy.parameters() if id(p) in frozen) == 2_923_335_408
    assert sum(p.numel() for p in policy.parameters() if id(p) not in frozen) == 430_098_464


def _constant_tower(path) -> dict[str, torch.Tensor]:
    """A `tiny` vision tower with every value 0.5, written to `path` as `vision.*` tensors."""
    tower = {
        f"vision.{k}": torch.full_like(v, 0.5)
        for k, v in Pi05Policy(load_config("sim_tiny").model).vision.state_dict().items()
    }
    save_file(tower, str(path))
    return tower


def test_init_vision_loads_only_the_tower_and_refuses_another_size(tmp_path, datasets):
    tower = _constant_tower(tmp_path / "tower.safetensors")
    path = write_config(tmp_path / "c.yaml", datasets, steps=1, save_interval=1, warmup_steps=0)
    config = load_config(
        str(path),
        ["--finetune=apft", f"--init_vision={tmp_path / 'tower.safetensors'}", f"--output_dir={tmp_path / 'run'}"],
    )
    final = load_file(str(train(config, show_progress=False) / "model.safetensors"))
    assert all(torch.equal(final[k], v) for k, v in tower.items())  # frozen under AP-FT: exactly as loaded
    torch.manual_seed(config.seed)
    key = "vlm.layers.0.self_attn.q_proj.weight"  # frozen too, and as the seed made it: only the tower was loaded
    assert torch.equal(final[key], Pi05Policy(config.model).state_dict()[key])
    save_file(
        {k: v[..., :1].contiguous() if v.ndim else v for k, v in tower.items()}, str(tmp_path / "small.safetensors")
    )
    bad = config.replace(init_vision=str(tmp_path / "small.safetensors"), output_dir=str(tmp_path / "bad"))
    with pytest.raises(CheckpointError, match="not this model's vision tower"):
        train(bad, show_progress=False)
    missing = config.replace(init_vision=str(tmp_path / "none.safetensors"), output_dir=str(tmp_path / "missing"))
    with pytest.raises(ConfigError, match="morphformer pretrain-vision"):
        train(missing, show_progress=False)
    assert not (tmp_path / "bad").exists() and not (tmp_path / "missing").exists()  # refused before writing


def test_freeze_vision_keeps_the_loaded_tower_and_trains_the_rest(tmp_path, datasets):
    tower = _constant_tower(tmp_path / "tower.safetensors")
    path = write_config(tmp_path / "c.yaml", datasets, steps=2, save_interval=2, warmup_steps=0, lr=1e-2)
    config = load_config(
        str(path),
        ["--freeze_vision=true", f"--init_vision={tmp_path / 'tower.safetensors'}", f"--output_dir={tmp_path / 'run'}"],
    )
    final = load_file(str(train(config, show_progress=False) / "model.safetensors"))
    assert all(torch.equal(final[k], v) for k, v in tower.items())
    torch.manual_seed(config.seed)
    initial = Pi05Policy(config.model).state_dict()
    changed = {k for k in final if not k.startswith("vision.") and not torch.equal(final[k], initial[k])}
    assert any(k.startswith("projector.") for k in changed) and any(k.startswith("vlm.") for k in changed)


def test_vision_lr_trains_the_tower_at_its_own_rate_and_resumes(tmp_path, datasets):
    path = write_config(tmp_path / "c.yaml", datasets, steps=2, save_interval=1, warmup_steps=0, lr=1e-2, min_lr=1e-2)
    config = load_config(str(path), ["--vision_lr=1e-4", f"--output_dir={tmp_path / 'run'}"])
    torch.manual_seed(config.seed)
    initial = Pi05Policy(config.model).state_dict()
    final = load_file(str(train(config, show_progress=False) / "model.safetensors"))
    # Adam moves each weight by at most about its group's lr per step (2 steps, no decay to speak of).
    moved = {k: (final[k] - initial[k]).abs().max().item() for k in final}
    tower = [v for k, v in moved.items() if k.startswith("vision.")]
    assert tower and max(tower) <= 2.1e-4 and max(tower) > 0
    assert max(v for k, v in moved.items() if not k.startswith("vision.")) > 2e-3
    resumed = train(config.replace(steps=3), resume=True, show_progress=False)
    assert resumed.name == "step_00000003"


def test_vision_lr_is_refused_where_the_tower_is_not_trained():
    with pytest.raises(ConfigError, match="freeze_vision is true"):
        TrainConfig(freeze_vision=True, vision_lr=1e-5)
    with pytest.raises(ConfigError, match="apft freezes the VLM"):
        TrainConfig(finetune="apft", vision_lr=1e-5)
    with pytest.raises(ConfigError, match="vision_lr must be a number > 0"):
        TrainConfig(vision_lr=0.0)


def test_a_run_from_a_base_checkpoint_starts_as_the_base_and_keeps_its_tokenizer_and_statistics(tmp_path, datasets):
    """`init_weights` naming a morphformer run: its EMA weights, tokenizer and statistics; a gated
    variant then samples exactly the base's actions before its first step (AP-FT, zero-init modules)."""
    from morphformer.data.normalize import load_norm_stats
    from morphformer.data.tokenizer import load_tokenizer
    from morphformer.policy import load_policy
    from morphformer.train import bindings, trainer
    from morphformer.train.trainer import _tokenizer_and_stats, load_initial_weights, open_datasets

    path = write_config(tmp_path / "a.yaml", datasets, steps=2, save_interval=2, warmup_steps=0, lr=1e-2)
    base_config = load_config(
        str(path), [f"--output_dir={tmp_path / 'base'}", "--ema_decay=0.5", "--prompts=[extra words]"]
    )
    base = train(base_config, show_progress=False)
    assert {"extra", "words"} <= set(load_tokenizer(base).ids)
    config = load_config(
        str(write_config(tmp_path / "b.yaml", datasets, preset="sim_tiny/kt_mix_film", steps=1)),
        ["--finetune=apft", "--model.morphology.kt_gate=true", f"--init_weights={tmp_path / 'base'}"],
    )
    torch.manual_seed(7)
    policy = Pi05Policy(config.model).eval()
    base_checkpoint = trainer.base_checkpoint(config)
    load_initial_weights(policy, config, None, report=False, base=base_checkpoint)
    reference = load_policy(base)  # the base as `eval` runs it: its EMA weights
    embodiments = bindings.load_embodiments(config)
    tokenizer, stats = _tokenizer_and_stats(
        config, config.model, open_datasets(config, embodiments, 16), None, base_checkpoint
    )
    assert tokenizer.vocab == load_tokenizer(base).vocab and stats.keys() == load_norm_stats(base).keys()
    g = torch.Generator().manual_seed(1)
    size = config.model.vision.image_size
    obs = Observation(
        images={"scene": torch.rand(2, 3, size, size, generator=g) * 2 - 1},
        image_masks={"scene": torch.ones(2, dtype=torch.bool)},
        tokens=torch.randint(0, tokenizer.vocab_size, (2, 8), generator=g),
        token_mask=torch.ones(2, 8, dtype=torch.bool),
    )
    noise = torch.randn(2, config.model.horizon, 32, generator=g)
    joints = EmbodimentBatch.from_embodiments([embodiments["panda"], embodiments["so101"]])
    with torch.no_grad():
        ours = policy.sample_actions(obs, joints, noise=noise, num_steps=2)
        theirs = reference.model.sample_actions(obs, None, noise=noise, num_steps=2)
    assert torch.allclose(ours, theirs, atol=1e-6, rtol=0)


def test_a_base_whose_tokenizer_lacks_a_task_word_is_refused_before_anything_is_written(tmp_path, datasets):
    base = train(
        load_config(
            str(write_config(tmp_path / "a.yaml", datasets, steps=1, save_interval=1, warmup_steps=0)),
            [f"--output_dir={tmp_path / 'base'}"],
        ),
        show_progress=False,
    )
    from morphformer.data.tokenizer import WordTokenizer

    WordTokenizer.from_tasks(["put the cube"]).save(base)  # a base that never saw "bowl"
    config = load_config(
        str(write_config(tmp_path / "b.yaml", datasets, steps=1)),
        [f"--init_weights={tmp_path / 'base'}", f"--output_dir={tmp_path / 'run'}"],
    )
    with pytest.raises(ConfigError, match="lacks the words bowl"):
        train(config, show_progress=False)
    assert not (tmp_path / "run").exists()


def test_apft_freezes_the_continuous_prefix_tokens_too():
    policy = Pi05Policy(load_config("sim_panda").model)
    frozen = {id(p) for m in frozen_modules(policy, "apft") for p in m.parameters()}
    assert all(id(p) in frozen for m in (policy.state_proj, policy.env_state_proj) for p in m.parameters())
    assert not any(id(p) in frozen for p in policy.expert.parameters())
