"""`morphformer sim list`, `morphformer sim show --embodiment E --task T --seed S --out FILE.png` and
`morphformer sim expert --embodiment E --task T --episodes N [--json]` (scripted-expert success) and
`morphformer sim qualify --embodiment PATH [--task T] [--episodes N]` (whether a derived-rig arm can do
the task; exit 1 with the reason if not). E may be a built-in name or a URDF path."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from morphformer.errors import SimError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True)
    sub.add_parser("list", help="embodiment/task pairs with their instructions")
    show = sub.add_parser("show", help="save the cameras' first frames side by side as a PNG")
    show.add_argument("--embodiment", required=True, help="a robot with a rig: name or URDF path")
    show.add_argument("--task", required=True, help="one of `sim list`'s tasks")
    show.add_argument("--seed", type=int, default=0, help="the scene's seed (default 0)")
    show.add_argument("--size", type=int, default=256, help="pixels per camera image (default 256)")
    show.add_argument("--out", type=Path, required=True, help="the PNG to write")
    expert = sub.add_parser("expert", help="scripted-expert success rate over seeded episodes (state mode)")
    expert.add_argument("--embodiment", required=True, help="a robot with a rig: name or URDF path")
    expert.add_argument("--task", required=True, help="one of `sim list`'s tasks")
    expert.add_argument("--episodes", type=int, default=100, help="seeded episodes (default 100)")
    expert.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    expert.add_argument("--json", action="store_true", help="print one JSON object")
    qualify = sub.add_parser("qualify", help="refuse an arm whose workspace or expert cannot do the task (exit 1)")
    qualify.add_argument("--embodiment", required=True, help="a URDF path (e.g. from `embodiment generate`) or name")
    qualify.add_argument("--task", default="can_in_mug", help="the task it must do (default can_in_mug)")
    qualify.add_argument("--episodes", type=int, default=20, help="sampled scenes for the expert (default 20)")
    qualify.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    qualify.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    from morphformer.sim.tasks import GENERATED_TASKS, TASKS

    if args.action == "list":  # generated arms (names generated_s{seed}_d{dof}) share GENERATED_TASKS
        rows = {
            **{f"{e}/{t}": task for (e, t), task in TASKS.items()},
            **{f"generated_*/{t}": task for t, task in GENERATED_TASKS.items()},
        }
        width = max(map(len, rows))
        for pair, task in rows.items():
            print(f"{pair:<{width}}  {task.time_limit:4.0f} s  {task.instruction!r}")
        return 0
    if args.action == "expert":
        return _expert(args)
    if args.action == "qualify":
        return _qualify(args)
    return _show(args)


def _expert(args: argparse.Namespace) -> int:
    import json
    import time

    from morphformer.sim.expert import measure_expert

    if args.episodes < 1:
        raise SimError(f"--episodes {args.episodes}: give at least 1")
    start = time.perf_counter()
    result = measure_expert(args.embodiment, args.task, range(args.seed, args.seed + args.episodes))
    result["seconds"] = round(time.perf_counter() - start, 1)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['embodiment']}/{args.task}: {result['successes']}/{result['episodes']} expert successes "
            f"({100 * result['success_rate']:.0f} %), mean time to success {result['mean_time_to_success']:.1f} s, "
            f"{result['seconds']:.0f} s"
        )
    return 0


def _qualify(args: argparse.Namespace) -> int:
    import json

    from morphformer.sim.derive import qualify
    from morphformer.sim.env import resolve_embodiment

    if args.episodes < 1:
        raise SimError(f"--episodes {args.episodes}: give at least 1")
    embodiment = resolve_embodiment(args.embodiment)
    verdict = qualify(embodiment, args.task, range(args.seed, args.seed + args.episodes))
    if args.json:
        print(json.dumps(verdict))
    elif verdict["accepted"]:
        expert = verdict["expert"]
        print(
            f"{embodiment.name}: accepted ({expert['successes']}/{expert['episodes']} expert successes on {args.task})"
        )
    else:
        print(f"{embodiment.name}: refused: {verdict['reason']}")
    return 0 if verdict["accepted"] else 1


def _show(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    import numpy as np
    from PIL import Image

    from morphformer.sim.env import make_env, resolve_embodiment
    from morphformer.sim.tasks import get_task

    embodiment = resolve_embodiment(args.embodiment)
    get_task(embodiment.name, args.task)  # unknown pairs fail before the scene is built
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise SimError(f"--out {out}: give a .png file name")
    if not out.parent.exists() or not os.access(out.parent, os.W_OK):
        raise SimError(f"--out {out}: directory {out.parent} does not exist or is not writable")
    env = make_env(embodiment, args.task, obs_mode="rgb", image_size=args.size)
    obs, _ = env.reset(seed=args.seed)
    env.close()
    frames = [obs["images"][name] for name in env.camera_names]
    Image.fromarray(np.concatenate(frames, axis=1)).save(out)
    print(
        f"{out}: {' | '.join(env.camera_names)} of {args.embodiment}/{args.task} seed {args.seed} ({env.instruction!r})"
    )
    return 0
