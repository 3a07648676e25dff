"""How imitable is a task from N demonstrations? A probe independent of the policy under study.

Behaviour cloning with a 3-layer MLP (width 512, MSE, AdamW, 3000 steps of batch 256: about a
minute on one core) from the state track's exact inputs (robot state + `observation.environment_state`)
to an action chunk in the binding's action space, then closed-loop on held-out seeds (0..trials-1)
with the same chunking as the benchmark (horizon 16, replanning every 8 steps). If this learner,
given the exact poses, cannot imitate a task, a transformer trained from scratch for minutes will
not either: docs/design/learning.md uses it to choose task layouts and action spaces.

    OMP_NUM_THREADS=1 python bench/imitability.py --embodiment panda --task cube_in_bowl \
        [--episodes 150] [--action-space delta] [--root DIR] [--trials 30] [--steps 3000] [--json]

Without --root it collects `--episodes` demonstrations (state mode, the action mode the action
space reads) into a temporary folder first. Prints the held-out success rate with its Wilson interval.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import argparse
import itertools
import json
import tempfile
import time
from pathlib import Path

HORIZON, REPLAN, WIDTH, BATCH = 16, 8, 512, 256


def collect_demos(embodiment: str, task: str, episodes: int, action_space: str, root: Path) -> Path:
    from morphformer.data.actions import COMMAND_MODE
    from morphformer.sim import collect

    config = collect.CollectConfig(
        embodiment, task, episodes, root, obs_mode="state", action_mode=COMMAND_MODE[action_space]
    )
    if collect.collect(config).short:
        raise SystemExit(f"collect {embodiment}/{task} fell short of {episodes} episodes")
    return root


def fit(inputs, targets, steps: int, seed: int):
    """MLP inputs [N, D] -> targets [N, K] on standardised values; returns predict([D]) -> [K]."""
    import torch

    torch.manual_seed(seed)
    x, y = torch.as_tensor(inputs, dtype=torch.float32), torch.as_tensor(targets, dtype=torch.float32)
    x_mean, x_std, y_mean, y_std = x.mean(0), x.std(0) + 1e-3, y.mean(0), y.std(0) + 1e-3
    x, y = (x - x_mean) / x_std, (y - y_mean) / y_std
    layers = [x.shape[1], WIDTH, WIDTH, WIDTH]
    net = torch.nn.Sequential(
        *[m for a, b in itertools.pairwise(layers) for m in (torch.nn.Linear(a, b), torch.nn.GELU())],
        torch.nn.Linear(WIDTH, y.shape[1]),
    )
    optimizer = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=1e-4)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, steps)
    for _ in range(steps):
        batch = torch.randint(0, len(x), (BATCH,))
        loss = ((net(x[batch]) - y[batch]) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        schedule.step()

    @torch.no_grad()
    def predict(row):
        return (net(((torch.as_tensor(row, dtype=torch.float32) - x_mean) / x_std)[None])[0] * y_std + y_mean).numpy()

    return predict, float(loss)


def probe(embodiment: str, task: str, root: Path, action_space: str, trials: int, steps: int, seed: int = 0) -> dict:
    import numpy as np

    from morphformer.data.actions import COMMAND_MODE
    from morphformer.data.dataset import DatasetSpec, EmbodimentDataset
    from morphformer.embodiment import load_embodiment
    from morphformer.evaluate.stats import wilson_interval
    from morphformer.sim import make_env
    from morphformer.train.presets import ENV_STATE_KEY

    spec = DatasetSpec(
        f"local/{root.name}", embodiment, root=str(root), action_space=action_space, env_state_key=ENV_STATE_KEY
    )
    dataset = EmbodimentDataset(spec, load_embodiment(embodiment), HORIZON)
    arrays = dataset.statistics_arrays()
    states, env_states = arrays["state"], arrays["env_state"]
    chunks = dataset.action_space.to_model(dataset.action_chunks(np.arange(len(states))), states)  # [N, H, J]
    start = time.perf_counter()
    predict, loss = fit(np.concatenate([states, env_states], 1), chunks.reshape(len(states), -1), steps, seed)
    train_s = time.perf_counter() - start

    env = make_env(embodiment, task, obs_mode="state", action_mode=COMMAND_MODE[action_space])
    successes = 0
    for trial in range(trials):
        obs, _ = env.reset(seed=trial)
        done, step = False, 0
        while not done:
            if step % REPLAN == 0:
                state = obs["state"]
                chunk = predict(np.concatenate([state, obs["environment_state"]])).reshape(HORIZON, -1)
                commands = dataset.action_space.to_robot(chunk, state)
            obs, _, terminated, truncated, info = env.step(commands[step % REPLAN].astype(np.float32))
            done, step = terminated or truncated, step + 1
        successes += bool(info["success"])
    low, high = wilson_interval(successes, trials)
    return {
        "embodiment": embodiment,
        "task": task,
        "action_space": action_space,
        "episodes": dataset.lerobot.num_episodes,
        "frames": len(states),
        "train_steps": steps,
        "final_loss": round(loss, 4),
        "train_s": round(train_s, 1),
        "successes": successes,
        "trials": trials,
        "sr": successes / trials,
        "ci_low": low,
        "ci_high": high,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--embodiment", default="panda")
    parser.add_argument("--task", default="cube_in_bowl")
    parser.add_argument("--episodes", type=int, default=150)
    parser.add_argument(
        "--action-space",
        choices=("absolute", "velocity", "delta"),
        default=None,
        help="default: the benchmark's binding for the embodiment (train/presets.py SIM_ACTION_SPACE)",
    )
    parser.add_argument("--root", type=Path, default=None, help="a state-track dataset collected in that action space")
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    from morphformer.train.presets import SIM_ACTION_SPACE

    space = args.action_space or SIM_ACTION_SPACE[args.embodiment]
    with tempfile.TemporaryDirectory() as tmp:
        root = args.root or collect_demos(args.embodiment, args.task, args.episodes, space, Path(tmp) / "demos")
        result = probe(args.embodiment, args.task, root, space, args.trials, args.steps)
    print(
        f"{result['embodiment']}/{result['task']} ({space}, {result['episodes']} demos): MLP on exact poses "
        f"{result['successes']}/{result['trials']} held-out = {100 * result['sr']:.0f}% "
        f"[{100 * result['ci_low']:.0f}, {100 * result['ci_high']:.0f}]"
    )
    if args.json:
        print(json.dumps(result))


if __name__ == "__main__":
    main()
