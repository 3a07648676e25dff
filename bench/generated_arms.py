"""Generated arms: qualify the fixed training and held-out lists, and draw a sheet of pictures.

    python bench/generated_arms.py record --seeds 0-47 --episodes 20 --out results/generated_arms/arms.json
    python bench/generated_arms.py sheet --seeds 0-11 --out results/generated_arms/sheet.png

`record` generates the arm of every seed, runs `sim.derive.qualify` on it (workspace over the
placement regions, expert success on seeds 0..episodes-1 of `can_in_mug`) and writes one JSON row
per arm, with its split ("training", "held_out": `TRAINING_ARMS`, `HELD_OUT_ARMS`; else null). `sheet` shows, per seed, the kinematic graph beside the scene
camera's first frame, titled with the arm's family and whether `qualify`'s workspace check passes.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

TASK = "can_in_mug"


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def _load(seed: int, folder: Path):
    from morphformer.embodiment import load_embodiment
    from morphformer.embodiment.generate import generate_arm

    arm = generate_arm(seed)
    path = folder / f"s{seed}" / "robot.urdf"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(arm.urdf)
    return arm, load_embodiment(path)


def record(seeds: list[int], episodes: int, out: Path) -> None:
    from morphformer.embodiment.generate import HELD_OUT_ARMS, TRAINING_ARMS
    from morphformer.sim.derive import qualify

    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for seed in seeds:
            split = "training" if seed in TRAINING_ARMS else "held_out" if seed in HELD_OUT_ARMS else None
            arm, embodiment = _load(seed, Path(folder))
            verdict = qualify(embodiment, TASK, range(episodes))
            expert = verdict["expert"] or {}
            rows.append(
                {
                    "split": split,
                    "seed": seed,
                    "name": arm.name,
                    "family": arm.family,
                    "reach_m": round(arm.reach, 3),
                    "base_x": verdict["base_x"],
                    "accepted": verdict["accepted"],
                    "reason": verdict["reason"],
                    "task": TASK,
                    "episodes": expert.get("episodes", 0),
                    "successes": expert.get("successes", 0),
                    "failed_seeds": expert.get("failed_seeds", []),
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=1) + "\n")


def sheet(seeds: list[int], out: Path, columns: int = 4) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from morphformer.embodiment.commands import draw_graph
    from morphformer.sim.derive import REACH_POINTS, workspace_gaps
    from morphformer.sim.env import make_env

    rows = -(-len(seeds) // columns)
    fig, axes = plt.subplots(rows, 2 * columns, figsize=(4.2 * columns, 2.3 * rows), squeeze=False)
    with tempfile.TemporaryDirectory() as folder:
        for k, seed in enumerate(seeds):
            arm, embodiment = _load(seed, Path(folder))
            gaps = workspace_gaps(embodiment)
            env = make_env(embodiment, TASK, obs_mode="rgb", image_size=192)
            obs, _ = env.reset(seed=0)
            env.close()
            ax_graph, ax_frame = axes[k // columns, 2 * (k % columns)], axes[k // columns, 2 * (k % columns) + 1]
            draw_graph(embodiment, ax_graph)
            ax_graph.set_title(f"seed {seed}: {arm.family}", fontsize=9)
            ax_frame.imshow(obs["images"]["scene"])
            reach = "covers the table" if not gaps else f"refused: {len(gaps)}/{len(REACH_POINTS)} points unreachable"
            ax_frame.set_title(f"reach {arm.reach:.2f} m, {reach}", fontsize=8)
            ax_frame.axis("off")
    for ax in axes.flat[2 * len(seeds) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print(f"{out}: {len(seeds)} generated arms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="action", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("--seeds", type=_seeds, default=_seeds("0-47"), help="first-last (default 0-47)")
    rec.add_argument("--episodes", type=int, default=20)
    rec.add_argument("--out", type=Path, required=True)
    sh = sub.add_parser("sheet")
    sh.add_argument("--seeds", type=_seeds, default=_seeds("0-11"), help="first-last (default 0-11)")
    sh.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if args.action == "record":
        record(args.seeds, args.episodes, args.out)
    else:
        sheet(args.seeds, args.out)


if __name__ == "__main__":
    main()
