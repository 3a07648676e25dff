"""The training loop: one code path for one CPU and for many GPUs (`accelerate launch`: DDP, or
FSDP2 with `fsdp: true`, see `train/fsdp.py`).

Per step: one mini-batch of ONE embodiment (`data.mixture`), flow-matching loss over its real
action dims, AdamW with warmup + cosine, gradient clipping, optional EMA of the trainable
weights. On a GPU: bf16 autocast and gradient checkpointing; on CPU: float32, no checkpointing.
A non-finite batch or loss stops the run naming the step and the sample; the last complete
checkpoint is never touched. SIGINT or SIGTERM (Ctrl-C, a scheduler's preemption) stops the run
after the step it is taking, with a checkpoint at that step (a second signal acts at once).
Resuming restores weights, optimizer, scheduler, EMA and every process's RNG state; batches are a
pure function of (seed, step), so the resumed run continues bit for bit on CPU.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import random
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from torch import nn

from morphformer.data.dataset import EmbodimentDataset
from morphformer.data.mixture import MixtureDataset, make_loader, make_sampler
from morphformer.data.normalize import NORM_STATS_FILE, EmbodimentStats
from morphformer.data.tokenizer import WordTokenizer, make_tokenizer, split_words
from morphformer.data.transforms import PolicyBatch, random_shift
from morphformer.errors import CheckpointError, ConfigError, TrainingDivergedError, TrainingStopped
from morphformer.model import Pi05Policy
from morphformer.model.configuration import size_of, variant_of
from morphformer.model.convert import load_pretrained, read_safetensors
from morphformer.train import bindings
from morphformer.train import checkpoint as ckpt
from morphformer.train import fsdp as sharding
from morphformer.train.check import check_config
from morphformer.train.checkpoint_check import ValidCheckpoint, non_finite, validate_checkpoint
from morphformer.train.config import CONFIG_FILE, TrainConfig, write_config_file
from morphformer.train.state_io import set_rng_state

METRICS_FILE = "metrics.jsonl"
EvalHook = Callable[[int, Path], None]  # (step, checkpoint folder), on the main process


class StopRequest:
    """Once installed, the first SIGINT or SIGTERM only records itself (`signal_number`), so the loop
    can finish its step and save; the handlers before it are back at once, so a second signal acts
    as it would have. Handlers can only be set from the main thread; elsewhere nothing changes."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, announce: bool):
        self.signal_number = 0
        self._announce = announce
        self._previous: dict[int, object] = {}

    def install(self) -> None:
        if threading.current_thread() is threading.main_thread():
            self._previous = {number: signal.signal(number, self._record) for number in self.SIGNALS}

    def restore(self) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, signal.SIG_DFL if handler is None else handler)

    def _record(self, number: int, frame) -> None:
        self.signal_number = number
        self.restore()
        if self._announce:
            name = signal.Signals(number).name
            sys.stderr.write(f"\n{name}: stopping after this step with a checkpoint (send it again to stop at once)\n")


def _batches(loader, stop: StopRequest):
    """`loader`'s batches; an error while a stop is pending ends them (Ctrl-C reaches the loader's
    worker processes too, and they exit), so the run still saves the last whole step."""
    batches = iter(loader)
    while True:
        try:
            yield next(batches)
        except StopIteration:
            return
        except Exception:
            if stop.signal_number:
                return
            raise


class LossModel(nn.Module):
    """DDP syncs gradients of what runs through `forward`, and FSDP gathers the root's parameters
    around it, so the loss is the wrapped forward."""

    def __init__(self, policy: Pi05Policy):
        super().__init__()
        self.policy = policy

    def forward(self, batch: PolicyBatch) -> dict[str, torch.Tensor]:
        """-> per-sample losses [b] by name (`Pi05Policy.compute_losses`): "loss" and its parts."""
        return self.policy.compute_losses(batch.obs, batch.actions, batch.action_dim_mask, batch.emb)


def load_vision(policy: Pi05Policy, path: str) -> None:
    """The `vision.*` tensors of a safetensors file -> `policy.vision`; all of the tower, in its shapes."""
    tower = {k.removeprefix("vision."): v for k, v in read_safetensors(path).items() if k.startswith("vision.")}
    expected = policy.vision.state_dict()
    wrong = sorted(set(expected) ^ set(tower)) + [
        k for k in tower if k in expected and tower[k].shape != expected[k].shape
    ]
    if wrong:
        raise CheckpointError(
            f"init_vision {path}: not this model's vision tower ({len(wrong)} keys missing, extra or of another "
            f"shape, e.g. vision.{wrong[0]}); it must hold vision.* of a tower of model.vision's size"
        )
    policy.vision.load_state_dict(tower)


def base_checkpoint(config: TrainConfig) -> ValidCheckpoint | None:
    """The morphformer checkpoint `init_weights` names (a step or run folder), validated whole; else
    None (pi0.5 weights from a file or the hub, or a random init). A run from such a base starts from
    its evaluated (EMA) weights and takes its tokenizer and statistics (`_tokenizer_and_stats`)."""
    path = Path(config.init_weights).expanduser() if config.init_weights else None
    if path is None or not path.is_dir():
        return None
    try:
        step = ckpt.resolve_checkpoint(path)
    except CheckpointError:  # a folder of pi0.5 safetensors (LeRobot's pretrained_model/ has no stats)
        return None
    return validate_checkpoint(step) if (step / NORM_STATS_FILE).is_file() else None


def load_initial_weights(
    policy: Pi05Policy,
    config: TrainConfig,
    start: ValidCheckpoint | None,
    report: bool,
    base: ValidCheckpoint | None = None,
) -> None:
    """The run's starting weights into `policy`: a checkpoint to resume from (`start`), else
    `init_weights` (pi0.5 weights, or a morphformer base checkpoint's EMA weights; morphology
    modules the base lacks keep their zero init; `base`: `base_checkpoint(config)`, read once by the
    caller) and `init_vision` (a vision tower) over its random init."""
    if start is not None:
        ckpt.load_into(policy, start.weights, start.directory)
        return
    if base is not None:
        loaded = load_pretrained(policy, {**base.weights, **(base.ema or {})})
        if report:
            print(
                f"init_weights {base.directory}: {len(loaded.loaded)} tensors loaded (EMA where kept), "
                f"{len(loaded.newly_initialised)} newly initialised",
                file=sys.stderr,
            )
    elif config.init_weights:
        loaded = load_pretrained(policy, resolve_weights(config.init_weights))
        if report:
            print(
                f"init_weights {config.init_weights}: {len(loaded.loaded)} tensors loaded, "
                f"{len(loaded.newly_initialised)} newly initialised",
                file=sys.stderr,
            )
    if config.init_vision:
        load_vision(policy, config.init_vision)


def shifted_images(batch: PolicyBatch, pad: int) -> PolicyBatch:
    """The batch with each camera image randomly shifted by up to `pad` pixels (`random_shift`; the
    global RNG, so that a resumed run draws what the uninterrupted one would)."""
    images = {slot: random_shift(image, pad) for slot, image in batch.obs.images.items()}
    return dataclasses.replace(batch, obs=dataclasses.replace(batch.obs, images=images))


def frozen_modules(policy: Pi05Policy, finetune: str, freeze_vision: bool = False) -> list[nn.Module]:
    """AP-FT freezes the VLM (SigLIP + projector + Gemma, and whatever else embeds the prefix); the expert, action/time projections and
    morphology modules train. Full-FT freezes nothing but, with `freeze_vision`, the SigLIP tower."""
    if finetune == "apft":  # the whole prefix: with the sim's continuous tokens, their projections too
        prefix = (policy.state_proj, policy.env_state_proj, policy.localization, policy.localization_proj)
        return [policy.vision, policy.projector, policy.vlm, *(m for m in prefix if m is not None)]
    return [policy.vision] if freeze_vision else []


def param_groups(trainable: dict[str, nn.Parameter], config: TrainConfig) -> tuple[dict[str, nn.Parameter], list[dict]]:
    """The optimiser's parameter groups: everything at `lr`, or, with `vision_lr`, the SigLIP tower
    (`vision.*`) in a second group at that peak; the schedule's factor scales both. Also returns
    `trainable` in the groups' order, which the optimiser state and the EMA are indexed by."""
    tower = {n: p for n, p in trainable.items() if config.vision_lr is not None and n.startswith("vision.")}
    rest = {n: p for n, p in trainable.items() if n not in tower}
    groups = [{"params": list(rest.values()), "lr": config.lr}]
    if tower:
        groups.append({"params": list(tower.values()), "lr": config.vision_lr})
    return {**rest, **tower}, groups


def lr_factor(step: int, config: TrainConfig) -> float:
    """Linear warmup to the peak, then cosine from the peak to `min_lr` at `steps` (warmup capped at `steps`)."""
    warmup = min(config.warmup_steps, config.steps)
    if step < warmup:
        return (step + 1) / (warmup + 1)
    progress = (step - warmup) / max(1, config.steps - warmup)
    floor = config.min_lr / config.lr
    return floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * min(1.0, progress)))


def open_datasets(config: TrainConfig, embodiments: dict, horizon: int) -> list[EmbodimentDataset]:
    if not config.datasets:
        raise ConfigError("the config has no datasets; add at least one (repo_id, embodiment, root)")
    unbound = [spec.label for spec in config.datasets if not spec.env_state_key]
    if config.model.localization_dim and unbound:
        raise ConfigError(
            f"model.localization_dim trains against the environment state, but {', '.join(unbound)} bind none; "
            "set env_state_key: observation.environment_state on each (morphformer collect records it)"
        )
    return [EmbodimentDataset(spec, embodiments[spec.embodiment], horizon) for spec in config.datasets]


def check_samples(datasets: list[EmbodimentDataset], transform) -> None:
    """Each dataset's first sample through the run's transform, then its state with each of the
    dataset's tasks (images left out: they do not change the prompt): a binding that does not fit
    or a prompt longer than max_token_len fails here, before the run folder is written."""
    for d in datasets:
        sample = d[0]
        transform(sample, d.embodiment.name)
        for task in d.tasks:
            transform({**sample, "images": {}, "task": task}, d.embodiment.name)


def compute_norm_stats(datasets: list[EmbodimentDataset], max_samples: int, seed: int) -> dict[str, EmbodimentStats]:
    """q01/q99 of state, action (as the model predicts it) and environment state per embodiment, over
    all its datasets' frames."""
    grouped: dict[str, list[dict[str, np.ndarray]]] = {}
    for d in datasets:
        grouped.setdefault(d.embodiment.name, []).append(d.statistics_arrays())
    for name, parts in grouped.items():
        if len({tuple(sorted(p)) for p in parts}) > 1:
            raise ConfigError(
                f"datasets of embodiment {name!r}: some have an environment state (env_state_key) and some not; bind them alike"
            )
    return {
        name: EmbodimentStats.from_arrays(
            {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}, max_samples, seed
        )
        for name, parts in grouped.items()
    }


def resolve_weights(source: str) -> Path:
    """A local safetensors file or folder, or a hub model id (its *.safetensors are downloaded)."""
    path = Path(source).expanduser()
    if path.exists():
        return path
    try:
        from huggingface_hub import snapshot_download

        return Path(snapshot_download(source, allow_patterns=["*.safetensors"]))
    except Exception as err:  # offline, gated, unknown id: one fix for the user
        raise ConfigError(
            f"init_weights {source!r}: not a local path and the hub download failed ({err}); pass a local model.safetensors"
        ) from err


def batch_problem(batch: PolicyBatch, per_sample_loss: torch.Tensor) -> str | None:
    """The first non-finite action/image value or per-sample loss [b], naming its sample; else None."""
    checks = [("action values", batch.actions.flatten(1))]
    checks += [(f"image {k} values", v.flatten(1)) for k, v in batch.obs.images.items()]
    checks += [("loss", per_sample_loss[:, None])]
    for what, values in checks:
        bad = (~torch.isfinite(values)).any(dim=1).nonzero()
        if len(bad):
            return f"non-finite {what} in sample {batch.sample_ids[int(bad[0])]}"
    return None


def _seed_process(seed: int, rank: int) -> None:
    torch.manual_seed(seed * 1000 + rank)
    np.random.seed(seed * 1000 + rank)
    random.seed(seed * 1000 + rank)


def _make_accelerator():
    """Placement and DDP only. Precision is our own `torch.autocast` (`use_bf16`): accelerate's
    process-wide state cannot change precision between two runs in one process (quickstart, tests).
    FSDP is ours too (`train/fsdp.py`); `accelerate launch --use_fsdp` only switches it on."""
    from accelerate import Accelerator
    from accelerate.utils import DistributedDataParallelKwargs

    # The VLM's last-layer MLP and final norm feed nothing (only its K/V do): unused in DDP terms.
    ddp = DistributedDataParallelKwargs(find_unused_parameters=True)
    return Accelerator(cpu=not torch.cuda.is_available(), mixed_precision="no", kwargs_handlers=[ddp])


def use_bf16(mixed_precision: str, device: torch.device) -> bool:
    """auto: bf16 autocast on a GPU that supports it; fp32 elsewhere. bf16 on CPU = CPU autocast."""
    if mixed_precision == "auto":
        return device.type == "cuda" and torch.cuda.is_bf16_supported()
    return mixed_precision == "bf16"


class _Logger:
    """metrics.jsonl + TensorBoard (+ wandb when enabled), main process only."""

    def __init__(self, config: TrainConfig, run_dir: Path, resume_step: int | None):
        self.path = run_dir / METRICS_FILE
        if resume_step is not None and self.path.is_file():  # steps after the checkpoint are redone
            kept = [line for line in self.path.read_text().splitlines() if json.loads(line)["step"] <= resume_step]
            self.path.write_text("".join(line + "\n" for line in kept))
        from torch.utils.tensorboard import SummaryWriter

        self.tensorboard = SummaryWriter(str(run_dir / "tensorboard"))
        self.wandb = None
        if config.wandb:
            try:
                import wandb
            except ImportError as err:
                raise ConfigError("wandb=true needs the wandb package: pip install wandb (or set wandb=false)") from err

            self.wandb = wandb.init(project="morphformer", name=config.name, config=config.to_dict(), resume="allow")

    def log(self, step: int, values: dict) -> None:
        with self.path.open("a") as f:
            f.write(json.dumps({"step": step, **values}) + "\n")
        for key, value in values.items():
            self.tensorboard.add_scalar(f"train/{key}", value, step)
        if self.wandb is not None:
            self.wandb.log(values, step=step)

    def close(self) -> None:
        self.tensorboard.close()
        if self.wandb is not None:
            self.wandb.finish()


def _tokenizer_and_stats(
    config: TrainConfig,
    model_config,
    datasets: list[EmbodimentDataset],
    start: ValidCheckpoint | None,
    base: ValidCheckpoint | None = None,
):
    """A resumed run keeps its checkpoint's tokenizer and statistics; a run from a base checkpoint
    takes the base's tokenizer (every task's words must be in it) and the base's statistics of the
    robots it knows (its frozen prefix reads states as the base normalised them), computing the
    others'; a fresh run builds both."""
    tasks = [t for d in datasets for t in d.tasks]
    if start is not None:
        tokenizer, norm_stats = start.tokenizer, start.norm_stats
    elif base is not None:
        tokenizer, known = base.tokenizer, base.norm_stats
        words = {w for t in tasks for w in split_words(t.replace("_", " "))}
        unknown = sorted(words - set(tokenizer.ids)) if isinstance(tokenizer, WordTokenizer) else []
        if unknown:
            raise ConfigError(
                f"init_weights {base.directory}: its tokenizer lacks the words {', '.join(unknown[:10])} of this "
                "run's tasks; train the base with them in its `prompts`"
            )
        new = [d for d in datasets if d.embodiment.name not in known]
        norm_stats = {**known, **(compute_norm_stats(new, config.norm_max_samples, config.seed) if new else {})}
        norm_stats = {name: s for name, s in norm_stats.items() if name in {d.embodiment.name for d in datasets}}
    else:
        tokenizer = make_tokenizer(config.tokenizer, [*tasks, *config.prompts], model_config.state_bins)
        norm_stats = compute_norm_stats(datasets, config.norm_max_samples, config.seed)
    if tokenizer.vocab_size > model_config.vocab_size:
        raise ConfigError(
            f"the tokenizer has {tokenizer.vocab_size} ids but the model has vocab_size "
            f"{model_config.vocab_size}; set --model.vocab_size={tokenizer.vocab_size} or use fewer task words"
        )
    return tokenizer, norm_stats


def _describe(
    config: TrainConfig,
    datasets: list[EmbodimentDataset],
    policy: Pi05Policy,
    trainable: dict,
    placement: str,
    start: str,
) -> None:
    """What is about to run, on stderr: model, data mixture, where (`placement`) and from what (`start`)."""
    total = sum(p.numel() for p in policy.parameters())  # DTensor numel: the full size
    share: dict[str, float] = {}
    for d in datasets:
        share[d.embodiment.name] = share.get(d.embodiment.name, 0.0) + d.spec.weight
    mixture = ", ".join(f"{name} {w / sum(share.values()):.0%}" for name, w in share.items())
    frames = sum(len(d) for d in datasets)
    model = f"{size_of(config.model) or 'custom size'}/{variant_of(config.model.morphology) or 'custom morphology'}"
    tower = (
        " (tower frozen)" if config.freeze_vision else (f" (tower {config.vision_lr:g})" if config.vision_lr else "")
    )
    lines = [
        f"{config.name}: {model} ({config.finetune}), {total / 1e6:.2f}M parameters, "
        f"{sum(p.numel() for p in trainable.values()) / 1e6:.2f}M trainable, H={config.model.horizon}",
        f"data: {len(datasets)} dataset(s), {frames} frames; batches by embodiment: {mixture}",
        f"{config.steps} steps x batch {config.batch_size}, peak lr {config.lr:g}{tower} on {placement}; {start}; logs in {config.run_dir}",
    ]
    print("\n".join(lines), file=sys.stderr)


RUN_LOCK = ".lock"


def lock_run_dir(run_dir: Path):
    """An exclusive lock on the run folder, held while the returned file is open: a second process
    training into the same folder (two studies that share a base, say) stops before it writes."""
    import fcntl

    run_dir.mkdir(parents=True, exist_ok=True)
    handle = (run_dir / RUN_LOCK).open("a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "a process"
        handle.close()
        raise ConfigError(
            f"{run_dir} is being trained by another process ({holder}); wait for it to finish or pass another --output"
        ) from None
    handle.seek(0)
    handle.truncate()
    handle.write(f"pid {os.getpid()}\n")
    handle.flush()
    return handle


def train(
    config: TrainConfig, resume: bool = False, on_eval: EvalHook | None = None, show_progress: bool = True
) -> Path:
    """Runs `config` to `config.steps`; returns the last checkpoint folder."""
    from morphformer.progress import progress_bar

    # `accelerate launch --use_fsdp` switches our FSDP on; taken out so that accelerate does not wrap the model itself
    if os.environ.pop("ACCELERATE_USE_FSDP", "").lower() == "true":
        config = config.replace(fsdp=True)
    accelerator = _make_accelerator()
    rank, world = accelerator.process_index, accelerator.num_processes
    fsdp = config.fsdp and world > 1  # one process has nothing to shard
    if config.batch_size % world:
        raise ConfigError(f"batch_size {config.batch_size} is not divisible by the {world} processes")
    run_dir = config.run_dir
    existing = ckpt.list_checkpoints(run_dir)
    if existing and not resume:
        raise ConfigError(
            f"{run_dir} already holds checkpoints (latest {existing[-1].name}); pass --resume or a new --output"
        )
    start_dir = existing[-1] if resume and existing else None
    # the checkpoint to resume from, every file validated (train/checkpoint_check.py) before anything is written
    start = validate_checkpoint(start_dir, rank) if start_dir is not None else None
    if start_dir is not None:
        ckpt.check_compatible(start_dir, config)
    elif config.init_vision and not Path(config.init_vision).is_file():  # before the datasets are read
        from morphformer.train.presets import PRESETS

        source = config.name if config.name in PRESETS else "<this run's config file>"
        raise ConfigError(
            f"init_vision {config.init_vision}: no such file; `morphformer pretrain-vision --config {source}` "
            "writes the tower there (its --out defaults to the config's init_vision)"
        )

    on_gpu = accelerator.device.type == "cuda"
    bf16 = use_bf16(config.mixed_precision, accelerator.device)
    model_config = config.model.replace(gradient_checkpointing=on_gpu and config.gradient_checkpointing)
    check_config(config)  # `morphformer check`: the bindings against the datasets' meta/ files, before any write
    embodiments = bindings.load_embodiments(config)
    if start_dir is not None:
        ckpt.check_same_embodiments(start_dir, embodiments)
    datasets = open_datasets(config, embodiments, model_config.horizon)
    base = base_checkpoint(config) if start is None else None  # validated and read once, used twice
    tokenizer, norm_stats = _tokenizer_and_stats(config, model_config, datasets, start, base)
    transform = bindings.make_transform(config, model_config, tokenizer, norm_stats, embodiments)
    check_samples(datasets, transform)
    setup = ckpt.RunSetup(config, tokenizer, norm_stats, embodiments)

    torch.manual_seed(config.seed)  # the same initial weights in every process that builds them
    # Under FSDP only the main process builds the weights; the others build the model on the meta
    # device and receive their shards from it (`sharding.shard`): one full model in host memory.
    builds_weights = not fsdp or accelerator.is_main_process
    with contextlib.nullcontext() if builds_weights else torch.device("meta"):
        policy = Pi05Policy(model_config)
    if builds_weights:
        load_initial_weights(policy, config, start, accelerator.is_main_process, base)
    if config.freeze_vision and not (config.init_weights or config.init_vision) and accelerator.is_main_process:
        print("freeze_vision without init_weights or init_vision: the tower stays at its random init", file=sys.stderr)
    for module in frozen_modules(policy, config.finetune, config.freeze_vision):
        module.requires_grad_(False)
    loss_model = LossModel(policy)
    if fsdp:
        sharding.shard(loss_model, policy, accelerator.device)
    trainable, groups = param_groups({n: p for n, p in policy.named_parameters() if p.requires_grad}, config)
    optimizer = torch.optim.AdamW(groups, lr=config.lr, betas=config.betas, eps=1e-8, weight_decay=config.weight_decay)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda step: lr_factor(step, config))
    ema = {k: p.detach().clone() for k, p in trainable.items()} if config.ema_decay else None
    step, rng_state = 0, None
    if start is not None:
        if ema is not None:
            if start.ema is None or start.ema.keys() != ema.keys():
                raise CheckpointError(
                    f"{start_dir}/ema.safetensors does not hold the EMA of this run's trainable weights"
                )
            ema = {
                k: sharding.shard_like(start.ema[k], p) for k, p in trainable.items()
            }  # the order the update zips against
        state, rng_state = start.training_state, start.rng_state
        optimizer.load_state_dict(sharding.shard_optimizer_state(state["optimizer"], list(trainable.values())))
        peaks = scheduler.base_lrs  # this config's lr (and vision_lr): a changed one counts from the first step on
        scheduler.load_state_dict(state["scheduler"])
        scheduler.base_lrs = peaks
        for group, peak in zip(optimizer.param_groups, peaks, strict=True):
            group["lr"] = peak * lr_factor(scheduler.last_epoch, config)
        step = start.step
    if not fsdp:  # FSDP is distributed already: accelerate then only places batches and reduces metrics
        loss_model, optimizer = accelerator.prepare(loss_model, optimizer)
    if ema is not None:
        ema = {k: v.to(accelerator.device) for k, v in ema.items()}
    if rng_state is not None:
        set_rng_state(rng_state)
    else:  # fresh run, or resumed on more processes than wrote the checkpoint (then not bit-exact)
        _seed_process(config.seed + step, rank)

    sampler = make_sampler(datasets, config.batch_size // world, config.seed, rank)
    loader = make_loader(MixtureDataset(datasets, transform), sampler, step, config.steps, config.num_workers)
    main = accelerator.is_main_process
    if main and show_progress:
        sharded = (
            " (FSDP: sharded per layer)"
            if fsdp
            else (" (fsdp=true: one process, nothing to shard)" if config.fsdp else "")
        )
        start = (
            f"resuming from {start_dir}"
            if start_dir
            else ("no checkpoint to resume: starting at step 0" if resume else "fresh run")
        )
        _describe(config, datasets, policy, trainable, f"{world} process(es){sharded}, {accelerator.device}", start)
    run_lock = lock_run_dir(run_dir) if main else None  # before the first write; released when train() ends
    if main:  # the run's config in one readable file: `morphformer train --config <run>/config.yaml` reruns it
        write_config_file(config, run_dir / CONFIG_FILE)
    logger = _Logger(config, run_dir, step if start_dir is not None else None) if main else None
    last_saved = start_dir

    def save(at: int) -> Path:
        # a checkpoint is never written with non-finite weights: the last good one stays the latest
        bad = non_finite({**dict(policy.named_parameters()), **{f"ema {k}": v for k, v in (ema or {}).items()}})
        if world > 1:
            flag = accelerator.reduce(torch.tensor([float(len(bad))], device=accelerator.device), "sum")
            bad = bad or (["in another process"] if flag.item() > 0 else [])
        if bad:
            raise diverged(f"{len(bad)} weight tensors hold NaN or inf (first {bad[0]}), not saved", at)
        final = ckpt.step_dir(run_dir, at)
        ckpt.write_rank_state(final, rank)
        # Under FSDP every process takes part in gathering the full state; the main process writes it.
        weights, optimizer_state, ema_state = sharding.full_state(
            [policy.state_dict(), optimizer.state_dict(), ema], keep=main
        )
        accelerator.wait_for_everyone()
        if main:
            training_state = {"optimizer": optimizer_state, "scheduler": scheduler.state_dict()}
            ckpt.write_checkpoint(final, at, setup, weights, training_state, ema_state)
            ckpt.prune_checkpoints(run_dir, config.keep_checkpoints)
        accelerator.wait_for_everyone()
        return final

    def diverged(message: str, at: int | None = None) -> TrainingDivergedError:
        """Step `at` (default: the one being taken) went wrong: the error to stop the run with."""
        kept = f"the last good checkpoint {last_saved} is kept" if last_saved else "no checkpoint was written yet"
        return TrainingDivergedError(f"step {step + 1 if at is None else at}: {message}; training stopped, {kept}")

    progress = progress_bar(
        total=config.steps,
        initial=step,
        disable=not (main and show_progress),
        desc=config.name,
        unit="step",
        dynamic_ncols=True,
    )
    window_start, window_steps, window_wait = time.perf_counter(), 0, 0.0
    loss_model.train()
    stop, stopped_by = StopRequest(announce=main), 0
    try:
        stop.install()
        waited_from = time.perf_counter()
        for batch in _batches(loader, stop):
            window_wait += time.perf_counter() - waited_from  # time the step sat waiting for data
            batch = batch.to(accelerator.device)
            if config.image_shift:
                batch = shifted_images(batch, config.image_shift)
            with torch.autocast(accelerator.device.type, dtype=torch.bfloat16, enabled=bf16):
                losses = loss_model(batch)
            per_sample = losses["loss"]
            problem, stopping = batch_problem(batch, per_sample), stop.signal_number
            if world > 1:  # every process stops at the same step, or the others hang in all-reduce
                flags = [float(problem is not None), float(stopping > 0)]
                flags = accelerator.reduce(torch.tensor(flags, device=accelerator.device), "sum").tolist()
                problem = problem or ("non-finite values in another process's batch" if flags[0] > 0 else None)
                stopping = stopping or (signal.SIGTERM if flags[1] > 0 else 0)
            if problem is not None:
                raise diverged(problem)
            loss = per_sample.mean()
            accelerator.backward(loss)
            grad_norm = accelerator.clip_grad_norm_(trainable.values(), config.grad_clip)  # DTensor-aware
            if not torch.isfinite(grad_norm):
                raise diverged("non-finite gradient norm")
            optimizer.step()
            scheduler.step()
            optimizer.zero_grad(set_to_none=True)
            if ema is not None:
                with torch.no_grad():
                    torch._foreach_lerp_(
                        list(ema.values()), [p.detach() for p in trainable.values()], 1 - config.ema_decay
                    )
            step += 1
            window_steps += 1
            progress.update(1)
            if step % config.log_interval == 0 or step == config.steps:
                elapsed = time.perf_counter() - window_start
                means = {name: part.detach().mean() for name, part in losses.items()}
                if world > 1:
                    means = {name: accelerator.reduce(value, reduction="mean") for name, value in means.items()}
                values = {
                    "loss": means.pop("loss").item(),
                    **{f"{name}_loss": value.item() for name, value in means.items()},
                    "lr": scheduler.get_last_lr()[0],
                    "grad_norm": float(grad_norm),
                    "samples_per_s": window_steps * config.batch_size / elapsed,
                    "data_wait": window_wait / elapsed,
                }
                progress.set_postfix(
                    loss=f"{values['loss']:.4f}",
                    lr=f"{values['lr']:.2e}",
                    sps=f"{values['samples_per_s']:.1f}",
                    refresh=False,
                )
                if logger:
                    logger.log(step, values)
                window_start, window_steps, window_wait = time.perf_counter(), 0, 0.0
            evaluate = on_eval is not None and config.eval_interval and step % config.eval_interval == 0
            if step % config.save_interval == 0 or step == config.steps or evaluate:
                last_saved = save(step)
                if evaluate and main:
                    on_eval(step, last_saved)
            if stopping:
                stopped_by = stopping
                break
            waited_from = time.perf_counter()
        if last_saved is None or last_saved.name != ckpt.step_dir(run_dir, step).name:
            last_saved = save(step)
        accelerator.end_training()
        stopped_by = stopped_by or stop.signal_number  # or it came while the loader was waiting
        if stopped_by and step < config.steps:
            name = signal.Signals(stopped_by).name
            raise TrainingStopped(
                f"{name} at step {step} of {config.steps}: saved {last_saved}; train on with --resume "
                "(`morphformer study run` resumes by itself)",
                stopped_by,
            )
    finally:  # a run that fails also lets the folder go: a retry in this process must not find it locked
        stop.restore()
        progress.close()
        if logger:
            logger.close()
        if run_lock is not None:
            run_lock.close()
    return last_saved
