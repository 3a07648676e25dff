"""Training throughput on CPU: is the data loader fast enough to keep the training step fed?

Two numbers for a preset (default `sim_panda_so101/kt_mix_film`, the `small` model):

- train step samples/s: forward + backward + AdamW step of the policy on batches already in
  memory (the loader excluded);
- loader samples/s: the mixture DataLoader alone (LeRobot decoding, normalisation, prompt,
  tokenisation, image resize, collation) with `--workers` worker processes;

and their ratio (target: loader >= 5x the step's consumption). The data are random LeRobot datasets
of the preset's embodiments with 64x64 images, written to a temporary folder (or pass
`--root DIR` to reuse them).

    OMP_NUM_THREADS=1 python bench/train_throughput.py [--preset P] [--steps 10] [--workers 1] [--json]
        [--compare-step-modes ROUNDS]   # + the step in eager fp32 / bf16 autocast / torch.compile, side by side
        [--batch-sizes 32,64,128]       # + the step's samples/s at each batch size, side by side
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import argparse
import json
import tempfile
import time
from pathlib import Path

TARGET_RATIO = 5.0


def _datasets(config, root: Path, image_size: int):
    from dataclasses import replace

    from morphformer.embodiment import load_embodiment
    from morphformer.testing.random_dataset import write_random_dataset

    specs = []
    for spec in config.datasets:
        path = root / spec.embodiment
        if not (path / "meta" / "info.json").is_file():
            joints = load_embodiment(spec.embodiment).joint_names
            cameras = ("scene", "wrist") if config.image_slots else ()
            write_random_dataset(
                path,
                joints,
                episodes=4,
                frames=40,
                image_size=image_size,
                tasks=("put the cube in the bowl",),
                cameras=cameras,
                env_state_dims=14 if spec.env_state_key else 0,
            )
        specs.append(replace(spec, root=str(path)))
    return config.replace(datasets=tuple(specs))


def measure(preset: str, steps: int, workers: int, root: Path, batch_size: int | None, rounds: int = 0) -> dict:
    import torch

    from morphformer.data.mixture import MixtureDataset, make_loader, make_sampler
    from morphformer.data.tokenizer import make_tokenizer
    from morphformer.model import Pi05Policy
    from morphformer.model.configuration import size_of
    from morphformer.train import bindings
    from morphformer.train.presets import PRESETS
    from morphformer.train.trainer import LossModel, compute_norm_stats, frozen_modules, open_datasets

    config = PRESETS[preset]
    config = config.replace(batch_size=batch_size or config.batch_size)
    model_config = config.model
    config = _datasets(config, root, model_config.vision.image_size)
    embodiments = bindings.load_embodiments(config)
    datasets = open_datasets(config, embodiments, model_config.horizon)
    tokenizer = make_tokenizer(config.tokenizer, [t for d in datasets for t in d.tasks], model_config.state_bins)
    transform = bindings.make_transform(
        config, model_config, tokenizer, compute_norm_stats(datasets, 10_000, 0), embodiments
    )
    mixture = MixtureDataset(datasets, transform)
    sampler = make_sampler(datasets, config.batch_size, config.seed)

    loader_steps = max(steps * 3, 20)
    loader = iter(make_loader(mixture, sampler, 0, loader_steps + 2, num_workers=workers))
    next(loader)  # worker start-up is not throughput
    start = time.perf_counter()
    batches = [next(loader) for _ in range(loader_steps)]
    loader_sps = loader_steps * config.batch_size / (time.perf_counter() - start)

    torch.manual_seed(0)
    policy = Pi05Policy(model_config)
    for module in frozen_modules(policy, config.finetune, config.freeze_vision):
        module.requires_grad_(False)
    model = LossModel(policy).train()
    optimizer = torch.optim.AdamW([p for p in policy.parameters() if p.requires_grad], lr=config.lr)

    def train_step(batch) -> None:
        model(batch)["loss"].mean().backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), config.grad_clip)
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)

    train_step(batches[0])  # warm-up (allocator, first-call overheads)
    start = time.perf_counter()
    for batch in batches[1 : steps + 1]:
        train_step(batch)
    train_sps = steps * config.batch_size / (time.perf_counter() - start)
    step_modes = compare_step_modes(model, policy, optimizer, config, batches[: steps + 1], rounds) if rounds else None
    return {
        **({"step_modes": step_modes} if step_modes else {}),
        "preset": preset,
        "model": size_of(config.model),
        "batch_size": config.batch_size,
        "threads": torch.get_num_threads(),
        "loader_workers": workers,
        "train_samples_per_s": round(train_sps, 2),
        "loader_samples_per_s": round(loader_sps, 2),
        "ratio": round(loader_sps / train_sps, 2),
        "target_ratio": TARGET_RATIO,
    }


STEP_MODES = ("eager", "bf16_autocast", "compile")


def compare_step_modes(model, policy, optimizer, config, batches, rounds: int) -> dict:
    """Training-step samples/s of each of STEP_MODES on the same batches, interleaved over `rounds`
    (median per mode), and each mode's speed-up over eager fp32 measured side by side."""
    import statistics

    import torch

    compiled = torch.compile(model)

    def step(mode: str, batch) -> None:
        forward = compiled if mode == "compile" else model
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=mode == "bf16_autocast"):
            loss = forward(batch)["loss"].mean()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), config.grad_clip)
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)

    start = time.perf_counter()
    step("compile", batches[0])  # compilation is not throughput; reported on its own
    compile_s = time.perf_counter() - start
    times: dict[str, list[float]] = {mode: [] for mode in STEP_MODES}
    for r in range(rounds):
        for mode in STEP_MODES if r % 2 == 0 else reversed(STEP_MODES):
            start = time.perf_counter()
            for batch in batches[1:]:
                step(mode, batch)
            times[mode].append((time.perf_counter() - start) / (len(batches) - 1))
    medians = {mode: statistics.median(t) for mode, t in times.items()}
    return {
        "compile_seconds": round(compile_s, 1),
        **{
            mode: {"samples_per_s": round(config.batch_size / t, 1), "speedup_vs_eager": round(medians["eager"] / t, 3)}
            for mode, t in medians.items()
        },
    }


def compare_batch_sizes(preset: str, sizes: list[int], steps: int, root: Path) -> dict[int, float]:
    """Training-step samples/s at each batch size, one after the other in this process. The tiny
    models' step is bound by per-op overhead, so a larger batch can cost less than its size."""
    return {size: measure(preset, steps, 0, root, size)["train_samples_per_s"] for size in sizes}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="sim_panda_so101/kt_mix_film")
    parser.add_argument("--steps", type=int, default=10, help="timed training steps")
    parser.add_argument("--workers", type=int, default=1, help="loader worker processes (the sim presets use 1)")
    parser.add_argument("--batch-size", type=int, default=None)
    parser.add_argument("--root", type=Path, default=None, help="folder for (or with) the random datasets")
    parser.add_argument(
        "--compare-step-modes",
        type=int,
        default=0,
        metavar="ROUNDS",
        help="also time the step eager / bf16 autocast / torch.compile side by side over ROUNDS interleaved rounds",
    )
    parser.add_argument(
        "--batch-sizes",
        type=lambda text: [int(size) for size in text.split(",")],
        default=None,
        metavar="B1,B2,...",
        help="also time the step at each of these batch sizes",
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        result = measure(
            args.preset, args.steps, args.workers, args.root or Path(tmp), args.batch_size, args.compare_step_modes
        )
        if args.batch_sizes:
            result["batch_sizes"] = compare_batch_sizes(
                args.preset, args.batch_sizes, args.steps, args.root or Path(tmp)
            )
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"{result['preset']} ({result['model']} model, batch {result['batch_size']}, {result['threads']} torch thread(s))"
    )
    print(f"  train step : {result['train_samples_per_s']:8.1f} samples/s")
    print(f"  loader     : {result['loader_samples_per_s']:8.1f} samples/s ({result['loader_workers']} worker(s))")
    verdict = "meets" if result["ratio"] >= TARGET_RATIO else "misses"
    print(f"  ratio      : {result['ratio']:8.1f}x ({verdict} the {TARGET_RATIO:g}x target)")
    for mode, row in result.get("step_modes", {}).items():
        if mode != "compile_seconds":
            print(f"  step {mode:14s}: {row['samples_per_s']:8.1f} samples/s, {row['speedup_vs_eager']:.2f}x eager")
    sizes = result.get("batch_sizes", {})
    for size, samples_per_s in sizes.items():
        ratio = samples_per_s / next(iter(sizes.values()))
        print(f"  step at batch {size:4d}: {samples_per_s:8.1f} samples/s, {ratio:.2f}x batch {next(iter(sizes))}")


if __name__ == "__main__":
    main()
