"""What the morphology modules cost, and how our pi0.5 compares with LeRobot's, side by side in one run.

1. Vanilla pi0.5 vs KT + Mix-Mask + FiLM (`kt_mix_film`) on the Franka Panda (J = 8), H = 16, G = 1:
   one training step (forward + backward + AdamW step) and one full 10-step `sample_actions`
   (prefix KV cache once, 10 Euler steps), on the `tiny` preset on the CPU (`--preset` for
   another), and on the full `pi05` preset (bfloat16) when CUDA is available; with `--pi05-cpu`
   also on the full `pi05` preset on the CPU in bfloat16, at batch `--pi05-batch` (default 1, a
   robot's inference call; minutes on one core with AMX bf16, ~15 GB of memory). A control case,
   the vanilla model with H + 8 action tokens, has the same suffix length as kt_mix_film. The
   cases of one comparison share one copy of the frozen prefix (SigLIP, projector, Gemma). The
   floating-point operations of both presets are also counted, on the `meta` device.
2. Our vanilla `Pi05Policy` vs LeRobot 0.6.1's `PI05Pytorch` (the model inside `PI05Policy`) on the
   parity test's config (`lerobot_parity`: 2-layer So400m-wide SigLIP, a 2-layer 2048-wide VLM with
   the full 257,152 vocabulary, a 2-layer 256-wide expert, 28x28 images, H = 8), float32 on the
   CPU, both from random weights, same inputs.

Training steps follow AP-FT (docs/design/training.md, "Optimisation"): the VLM (SigLIP + Gemma) is
frozen, the expert, projections, time MLP and morphology modules train (LeRobot:
`train_expert_only=True`). Each measurement is the median over `--reps` repetitions after one
warm-up; the cases of one comparison are interleaved (A B C, C B A, ...) so that load on a shared
machine hits both alike.

Targets, the method's cost budget: inference <= 1.05x, training step <= 1.10x; ours vs LeRobot <= 1.0x.

    python bench/morphology_overhead.py [--reps 7] [--preset tiny] [--batch 8] [--skip-lerobot] [--json]
                                        [--pi05-cpu [--pi05-batch 1] [--pi05-reps 3]]

With --json the last line is one JSON object: inference_ratio, train_ratio (CPU preset),
vs_lerobot_inference_ratio, vs_lerobot_train_ratio, the ratios against the control
(`*_vs_control`), the FLOP ratios (`flop_*`, `pi05_flop_*`), the CUDA full-preset ratios when run
(`pi05_inference_ratio`, ...), the CPU bfloat16 full-preset ones with --pi05-cpu
(`pi05_cpu_inference_ratio`, `pi05_cpu_train_ratio`, `pi05_cpu_*_vs_control`) and every raw median
in seconds (`pi05_cpu_vanilla_sample`, ...). --pi05-cpu exits with 2 before any timing when
/proc/meminfo's MemAvailable is below its estimated need.
"""

from __future__ import annotations

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import argparse
import gc
import json
import re
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import torch

from morphformer.embodiment import load_embodiment
from morphformer.embodiment.core import EmbodimentBatch
from morphformer.model import Observation, Pi05Config, Pi05Policy, get_config

CAMERAS = ("base", "wrist")
HORIZON = 16  # H of the comparison (the paper's DROID protocol); every preset is run with it
TARGETS = {
    "inference_ratio": 1.05,
    "train_ratio": 1.10,
    "vs_lerobot_inference_ratio": 1.0,
    "vs_lerobot_train_ratio": 1.0,
}
FROZEN = ("vision.", "projector.", "vlm.")  # AP-FT: the prefix modules, frozen in every training step
# Memory of the CPU bfloat16 run (`pi05_cpu_bytes`), from parameter counts at 2 bytes per bfloat16
# number: the shared frozen prefix holds weights only (2 B/param); each case's trained parameters
# hold weights and AdamW's two moments (6 B/param), one case at a time also gradients (2 B/param).
# ACTIVATION_BYTES per sample covers activations, the KV cache and the process itself.
BF16_BYTES = 2
ACTIVATION_BYTES = 2 * 2**30


def make_inputs(config: Pi05Config, batch: int, cameras: tuple[str, ...], prompt_tokens: int, device: str):
    """Random observation (prompt padded to max_token_len), panda actions (8 real dims) and its EmbodimentBatch."""
    g = torch.Generator().manual_seed(0)
    s = config.vision.image_size
    length = min(config.max_token_len, 2 * prompt_tokens)
    token_mask = torch.arange(length)[None].expand(batch, -1) < prompt_tokens
    obs = Observation(
        images={c: torch.rand(batch, 3, s, s, generator=g) * 2 - 1 for c in cameras},
        image_masks={c: torch.ones(batch, dtype=torch.bool) for c in cameras},
        tokens=torch.randint(0, config.vocab_size, (batch, length), generator=g),
        token_mask=token_mask,
    ).to(device)
    panda = load_embodiment("panda")
    joints = panda.num_joints
    actions = torch.zeros(batch, config.horizon, config.max_action_dim)
    actions[..., :joints] = torch.rand(batch, config.horizon, joints, generator=g) * 2 - 1
    dims = torch.zeros(batch, config.max_action_dim, dtype=torch.bool)
    dims[:, :joints] = True
    emb = EmbodimentBatch.from_embodiments([panda]).repeat(batch).to(device)
    return obs, actions.to(device), dims.to(device), emb


def synchronise(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def log(message: str) -> None:
    """A progress line on stderr (the full-size runs take minutes)."""
    print(message, file=sys.stderr, flush=True)


def interleaved_medians(
    cases: dict[str, Callable[[], object]], reps: int, device: str, progress: bool = False
) -> dict[str, float]:
    """One warm-up each, then `reps` rounds of every case in turn -> median seconds per case.

    Every other round runs the cases in reverse order (A B C, C B A, ...), so that neither drift
    nor a case's place in the round favours one case.

    On the CPU the clock is this process's CPU time (`time.process_time`): the benchmark runs on one
    thread, and on a shared machine wall time also counts the time the scheduler gives to others.
    On CUDA it is wall time around a synchronised call. With `progress`, one stderr line per call.
    """
    clock = time.perf_counter if device.startswith("cuda") else time.process_time
    times: dict[str, list[float]] = {name: [] for name in cases}
    for rep in range(reps + 1):  # rep 0: the warm-up, not counted
        for name, run in list(cases.items())[:: -1 if rep % 2 else 1]:
            synchronise(device)
            start = clock()
            run()
            synchronise(device)
            seconds = clock() - start
            if rep:
                times[name].append(seconds)
            if progress:
                log(f"  {f'round {rep}/{reps}' if rep else 'warm-up'}  {name}: {seconds:.2f} s")
    return {name: statistics.median(t) for name, t in times.items()}


def freeze_vlm(model: torch.nn.Module, frozen_prefixes: tuple[str, ...]) -> list[torch.nn.Parameter]:
    """AP-FT: parameters under `frozen_prefixes` stop training; returns the trainable ones."""
    trainable = []
    for name, param in model.named_parameters():
        param.requires_grad_(not name.startswith(frozen_prefixes))
        if param.requires_grad:
            trainable.append(param)
    return trainable


def our_cases(policy: Pi05Policy, inputs, tag: str) -> dict[str, Callable[[], object]]:
    """`{tag}_train` and `{tag}_sample` closures for one of our policies."""
    obs, actions, dims, emb = inputs
    optimizer = torch.optim.AdamW(freeze_vlm(policy, FROZEN), lr=1e-5)

    def train() -> None:
        policy.train()
        policy.compute_loss(obs, actions, dims, emb).mean().backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)

    def sample() -> torch.Tensor:
        policy.eval()
        return policy.sample_actions(obs, emb)

    return {f"{tag}_train": train, f"{tag}_sample": sample}


def overhead_configs(preset: str) -> dict[str, Pi05Config]:
    """The cases of `morphology_overhead`: vanilla, kt_mix_film and the control, the vanilla model
    with H + N action tokens (N = the panda's J kinematic tokens, G = 1, M = 0)."""
    num_kt = load_embodiment("panda").num_joints
    return {
        "vanilla": get_config(preset, horizon=HORIZON),
        "kt_mix_film": get_config(preset, "kt_mix_film", horizon=HORIZON),
        "control": get_config(preset, horizon=HORIZON + num_kt),
    }


@contextmanager
def default_dtype(dtype: torch.dtype) -> Iterator[None]:
    """Modules built inside create their parameters in `dtype`."""
    previous = torch.get_default_dtype()
    torch.set_default_dtype(dtype)
    try:
        yield
    finally:
        torch.set_default_dtype(previous)


def build_policy(
    config: Pi05Config, device: str, dtype: torch.dtype, prefix_from: Pi05Policy | None = None
) -> Pi05Policy:
    """A random-weight policy built directly on `device` in `dtype` (no float32 copy of a bfloat16 one).

    With `prefix_from`, its frozen prefix (vision, projector, vlm; `FROZEN`) is replaced by that
    policy's modules: one copy of the prefix, ~88% of pi05's parameters, serves every case.
    """
    with default_dtype(dtype), torch.device(device):
        policy = Pi05Policy(config).to(dtype=dtype)  # .to: only what a module creates in float32 on purpose
    if prefix_from is not None:
        for module in (name.rstrip(".") for name in FROZEN):
            setattr(policy, module, getattr(prefix_from, module))
        gc.collect()
    return policy


def pi05_cpu_bytes(configs: dict[str, Pi05Config], batch: int) -> int:
    """Estimated peak bytes of `morphology_overhead` over `configs` in bfloat16 (see ACTIVATION_BYTES),
    from their parameters counted on the `meta` device: the larger of building (a case's own prefix
    exists until it is replaced) and timing (every case's AdamW state)."""
    policies = [build_policy(config, "meta", torch.bfloat16) for config in configs.values()]
    trained = [sum(p.numel() for p in freeze_vlm(policy, FROZEN)) for policy in policies]
    prefix = sum(p.numel() for p in policies[0].parameters()) - trained[0]
    building = 2 * prefix + sum(trained)
    timing = prefix + 3 * sum(trained) + max(trained)
    return BF16_BYTES * max(building, timing) + ACTIVATION_BYTES * batch


def morphology_overhead(
    preset: str, batch: int, reps: int, device: str, dtype: torch.dtype, progress: bool = False
) -> dict[str, float]:
    """Vanilla vs kt_mix_film on `preset`: median seconds of each case and the ratios.

    Also a control (`overhead_configs`): a suffix as long as kt_mix_film's. kt_mix_film / control
    isolates what the morphology code costs beyond the longer suffix that the method itself asks for.
    The cases share the vanilla policy's frozen prefix (`build_policy`). With `progress`, stderr lines.
    """
    torch.manual_seed(0)
    cases, vanilla = {}, None
    for tag, config in overhead_configs(preset).items():
        if progress:
            log(f"building {tag} ({preset}, {device}, {dtype}, batch {batch})")
        policy = build_policy(config, device, dtype, prefix_from=vanilla)
        vanilla = policy if vanilla is None else vanilla
        inputs = make_inputs(config, batch, CAMERAS, config.max_token_len // 2, device)
        cases |= our_cases(policy, inputs, tag)
    medians = interleaved_medians(cases, reps, device, progress)
    return medians | {
        "inference_ratio": medians["kt_mix_film_sample"] / medians["vanilla_sample"],
        "train_ratio": medians["kt_mix_film_train"] / medians["vanilla_train"],
        "inference_ratio_vs_control": medians["kt_mix_film_sample"] / medians["control_sample"],
        "train_ratio_vs_control": medians["kt_mix_film_train"] / medians["control_train"],
    }


def flop_ratios(preset: str, batch: int) -> dict[str, float]:
    """kt_mix_film / vanilla in floating-point operations (torch's FlopCounterMode on the `meta`
    device: shapes only, no memory, so the full-size preset is counted on any machine)."""
    from torch.utils.flop_counter import FlopCounterMode

    flops = {}
    for tag, variant in (("vanilla", "baseline"), ("kt_mix_film", "kt_mix_film")):
        config = get_config(preset, variant, horizon=HORIZON)
        with torch.device("meta"):
            policy = Pi05Policy(config)
        obs, actions, dims, emb = (
            x.to("meta") for x in make_inputs(config, batch, CAMERAS, config.max_token_len // 2, "cpu")
        )
        freeze_vlm(policy, FROZEN)
        with FlopCounterMode(display=False) as counter:
            policy.eval().sample_actions(obs, emb, noise=torch.zeros_like(actions))
        flops[f"{tag}_sample"] = counter.get_total_flops()
        time = torch.full((batch,), 0.5, device="meta")
        with FlopCounterMode(display=False) as counter:
            policy.train().compute_loss(
                obs, actions, dims, emb, noise=torch.zeros_like(actions), time=time
            ).mean().backward()
        flops[f"{tag}_train"] = counter.get_total_flops()
    return {
        "flop_inference_ratio": flops["kt_mix_film_sample"] / flops["vanilla_sample"],
        "flop_train_ratio": flops["kt_mix_film_train"] / flops["vanilla_train"],
    }


def lerobot_cases(config: Pi05Config, inputs) -> dict[str, Callable[[], object]]:
    """LeRobot's own PI05Pytorch at `config`'s sizes (`morphformer.testing.lerobot_peer`, as in the
    parity test), AP-FT (`train_expert_only`)."""
    from lerobot.policies.pi05 import modeling_pi05

    from morphformer.testing.lerobot_peer import lerobot_config, lerobot_sizes

    obs, actions, dims, _ = inputs
    with lerobot_sizes(config):
        model = modeling_pi05.PI05Pytorch(lerobot_config(config, train_expert_only=True))
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-5)
    images = [obs.images[c] for c in obs.images]
    image_masks = [obs.image_masks[c] for c in obs.images]
    real_dims = dims[:, None].float()

    def train() -> None:
        model.train()
        noise, time = torch.randn_like(actions), torch.rand(len(actions)) * 0.999 + 0.001
        error = model(images, image_masks, obs.tokens, obs.token_mask, actions, noise, time)  # [b, H, 32]
        ((error * real_dims).sum() / (real_dims.sum() * actions.shape[1])).backward()  # mean over real dims
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)

    def sample() -> torch.Tensor:
        model.eval()
        return model.sample_actions(images, image_masks, obs.tokens, obs.token_mask)

    return {"lerobot_train": train, "lerobot_sample": sample}


def versus_lerobot(batch: int, reps: int) -> dict[str, float]:
    """Our vanilla model vs LeRobot's on the parity preset `lerobot_parity` (CPU, float32, interleaved)."""
    torch.manual_seed(0)
    config = get_config("lerobot_parity")
    inputs = make_inputs(config, batch, CAMERAS, prompt_tokens=16, device="cpu")
    cases = our_cases(Pi05Policy(config), inputs, "ours") | lerobot_cases(config, inputs)
    medians = interleaved_medians(cases, reps, "cpu")
    return medians | {
        "vs_lerobot_inference_ratio": medians["ours_sample"] / medians["lerobot_sample"],
        "vs_lerobot_train_ratio": medians["ours_train"] / medians["lerobot_train"],
    }


def proc_text(path: str) -> str:
    """A /proc file's text; "" where there is none (not Linux)."""
    try:
        with open(path) as f:
            return f.read()
    except OSError:
        return ""


def pi05_cpu_problem(batch: int) -> str | None:
    """Why `--pi05-cpu` cannot run here (MemAvailable below `pi05_cpu_bytes`), or None. Warns on
    stderr when the CPU has no bfloat16 matmul instructions (amx_bf16, avx512_bf16): it still runs."""
    need = pi05_cpu_bytes(overhead_configs("pi05"), batch)
    available = re.search(r"^MemAvailable:\s+(\d+) kB$", proc_text("/proc/meminfo"), re.MULTILINE)
    if available and int(available[1]) * 1024 < need:
        return (
            f"--pi05-cpu needs about {need / 2**30:.1f} GiB of memory, {int(available[1]) / 2**20:.1f} GiB is available"
        )
    if not {"amx_bf16", "avx512_bf16"} & set(proc_text("/proc/cpuinfo").split()):
        log("warning: this CPU has no amx_bf16 / avx512_bf16 (or no /proc/cpuinfo): --pi05-cpu will be very slow")
    return None


def print_table(title: str, rows: list[tuple[str, str, str, float]]) -> None:
    print(f"\n{title}")
    print(f"  {'measurement':<34} {'case':<34} {'median':>10}")
    for measurement, case, unit, value in rows:
        print(f"  {measurement:<34} {case:<34} {value:>9.4f}{unit}")


def overhead_rows(medians: dict[str, float]) -> list[tuple[str, str, str, float]]:
    rows = []
    for measurement, key, ratio in (
        ("training step (fwd+bwd+AdamW)", "train", "train_ratio"),
        ("sample_actions (10 steps)", "sample", "inference_ratio"),
    ):
        rows += [
            (measurement, f"vanilla (H={HORIZON})", "s", medians[f"vanilla_{key}"]),
            ("", f"kt_mix_film ({HORIZON} + 8 tokens)", "s", medians[f"kt_mix_film_{key}"]),
            ("", f"control: vanilla with H={HORIZON + 8}", "s", medians[f"control_{key}"]),
            ("", "ratio kt_mix_film / vanilla", "x", medians[ratio]),
            ("", "ratio kt_mix_film / control", "x", medians[f"{ratio}_vs_control"]),
        ]
    return rows


def print_targets(results: dict[str, float]) -> None:
    """Each target (`TARGETS`) against what this run measured (the CPU preset, and the full preset
    on CUDA / with --pi05-cpu when run), with the counted FLOP ratio, which bounds a measured
    overhead ratio from below: no implementation of the method does less work."""
    print("\ntargets:")
    for key, target in TARGETS.items():
        runs = [""] + (["pi05_", "pi05_cpu_"] if key in ("inference_ratio", "train_ratio") else [])
        measured = [run for run in runs if run + key in results]
        if not measured:
            print(f"  {key:<34} <= {target}: not measured in this run")
        for run in measured:
            value = results[run + key]
            flops = results.get(("pi05_" if run else "") + "flop_" + key)
            bound = "" if flops is None else f" (counted FLOPs alone: {flops:.3f}x)"
            print(f"  {run + key:<34} {value:.3f}x <= {target}: {'met' if value <= target else 'not met'}{bound}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reps", type=int, default=7, help="timed repetitions per case (median reported)")
    parser.add_argument("--preset", default="tiny", help="model preset timed on the CPU (default: tiny)")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--skip-lerobot", action="store_true", help="skip the LeRobot comparison")
    parser.add_argument("--json", action="store_true", help="end with one JSON line of every number")
    parser.add_argument(
        "--pi05-cpu", action="store_true", help="also time the full pi05 preset on the CPU in bfloat16 (minutes)"
    )
    parser.add_argument("--pi05-batch", type=int, default=1, help="batch of --pi05-cpu (default: 1, one robot)")
    parser.add_argument("--pi05-reps", type=int, default=3, help="timed repetitions per case of --pi05-cpu")
    args = parser.parse_args()
    if args.pi05_cpu and (problem := pi05_cpu_problem(args.pi05_batch)):
        print(f"error: {problem}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)  # per-core numbers, comparable on a shared machine (see interleaved_medians)

    results: dict[str, float] = {}
    cpu = morphology_overhead(args.preset, args.batch, args.reps, "cpu", torch.float32)
    results |= cpu
    title = f"{args.preset} preset, CPU float32: vanilla vs KT + Mix + FiLM (panda J=8, H={HORIZON}, G=1)"
    print_table(title, overhead_rows(cpu))
    counted = {preset: flop_ratios(preset, args.batch) for preset in (args.preset, "pi05")}
    results |= counted[args.preset] | {f"pi05_{k}": v for k, v in counted["pi05"].items()}
    print_table(
        "floating-point operations, kt_mix_film / vanilla (counted on the meta device)",
        [
            (measurement, preset, "x", counted[preset][key])
            for measurement, key in (
                ("training step (fwd+bwd)", "flop_train_ratio"),
                ("sample_actions (10 steps)", "flop_inference_ratio"),
            )
            for preset in (args.preset, "pi05")
        ],
    )
    if torch.cuda.is_available():
        full = morphology_overhead("pi05", args.batch, args.reps, "cuda", torch.bfloat16, progress=True)
        results |= {f"pi05_{k}": v for k, v in full.items()}
        print_table(
            f"pi05 preset, CUDA bfloat16: vanilla vs KT + Mix + FiLM (panda J=8, H={HORIZON}, G=1)", overhead_rows(full)
        )
    if args.pi05_cpu:
        full = morphology_overhead("pi05", args.pi05_batch, args.pi05_reps, "cpu", torch.bfloat16, progress=True)
        results |= {f"pi05_cpu_{k}": v for k, v in full.items()}
        title = f"pi05 preset, CPU bfloat16, batch {args.pi05_batch}: vanilla vs KT + Mix + FiLM (panda J=8, H={HORIZON}, G=1)"
        print_table(title, overhead_rows(full))
    gc.collect()
    if not args.skip_lerobot:
        versus = versus_lerobot(batch=2, reps=args.reps)
        results |= versus
        print_table(
            "lerobot_parity preset, CPU float32: our vanilla Pi05Policy vs LeRobot 0.6.1 PI05Pytorch",
            [
                ("training step (fwd+bwd+AdamW)", "ours", "s", versus["ours_train"]),
                ("", "lerobot", "s", versus["lerobot_train"]),
                ("", "ratio", "x", versus["vs_lerobot_train_ratio"]),
                ("sample_actions (10 steps)", "ours", "s", versus["ours_sample"]),
                ("", "lerobot", "s", versus["lerobot_sample"]),
                ("", "ratio", "x", versus["vs_lerobot_inference_ratio"]),
            ],
        )
    print_targets(results)
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
