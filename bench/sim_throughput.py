"""Simulator throughput on one core, per embodiment/task: is a 300-episode evaluation affordable?

For each task the scripted expert runs a few seeded episodes twice, once state-only
(`obs_mode="state"`, no renderer) and once with the two 64x64 cameras rendered every control
step. `env.reset` and `env.step` are timed apart from the expert's own computation, so:

- steps/s: control steps per second of `env.step` alone (physics substeps, plus rendering of both
  cameras with cameras on; rendered frames/s = 2 x that);
- reset: `env.reset` (it compiles a fresh MuJoCo model per seed);
- expert episode: wall time of a whole expert episode, expert computation included;
- 300 episodes: 300 x (reset + time-limit steps / steps/s), the worst case of an evaluation in which
  every episode runs to the task's time limit; policy inference is not included.

Targets, the simulation budget of an evaluation: 300 episodes state-only <= 3 min and with 64x64
cameras <= 10 min on one core.
Rendering is pinned to one thread (`LP_NUM_THREADS=1` for Mesa llvmpipe) and everything is timed in
process CPU time, so the figures are per core even on a busy shared machine; wall-clock rates are
reported beside them (equal on an idle core).

    python bench/sim_throughput.py [--episodes 3] [--task panda/cube_in_bowl] [--json]
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("LP_NUM_THREADS", "1")  # llvmpipe renders on one thread: a per-core figure
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import time
from dataclasses import asdict, dataclass

EVAL_EPISODES = 300
TARGET_STATE_S = 3 * 60
TARGET_RGB_S = 10 * 60
IMAGE_SIZE = 64


@dataclass(frozen=True)
class Timing:
    """One obs mode's measurements over the expert episodes of one task (CPU time unless `wall_`)."""

    steps_per_s: float
    wall_steps_per_s: float
    reset_s: float
    expert_episode_s: float
    expert_successes: int
    episodes: int
    eval_300_s: float  # projected worst case, see the module docstring


class Stopwatch:
    """Accumulates process CPU time and wall time over `with` blocks."""

    def __init__(self):
        self.cpu = self.wall = 0.0

    def __enter__(self):
        self._cpu, self._wall = time.process_time(), time.perf_counter()

    def __exit__(self, *exc):
        self.cpu += time.process_time() - self._cpu
        self.wall += time.perf_counter() - self._wall


@dataclass(frozen=True)
class TaskThroughput:
    embodiment: str
    task: str
    control_hz: float
    max_episode_steps: int
    state: Timing
    rgb: Timing

    @property
    def rgb_frames_per_s(self) -> float:
        return round(2 * self.rgb.steps_per_s, 1)  # scene + wrist camera per control step


def time_expert(embodiment: str, task: str, obs_mode: str, seeds: range) -> tuple[Timing, int, float]:
    """Run the expert on `seeds`; returns (timing, max_episode_steps, control_hz)."""
    from morphformer.sim import make_env, make_expert

    rendering = obs_mode == "rgb"
    env = make_env(
        embodiment, task, obs_mode=obs_mode, image_size=IMAGE_SIZE, render_mode="rgb_array" if rendering else None
    )
    stepping, resetting, whole = Stopwatch(), Stopwatch(), Stopwatch()
    steps = successes = 0
    for seed in seeds:
        with whole:
            with resetting:
                obs, info = env.reset(seed=seed)
            expert = make_expert(env, seed)
            done = False
            while not done:
                action = expert.act(obs)
                with stepping:
                    obs, _, terminated, truncated, info = env.step(action)
                steps += 1
                done = terminated or truncated
        successes += bool(info["success"])
    env.close()
    steps_per_s = steps / stepping.cpu
    reset_s = resetting.cpu / len(seeds)
    max_steps = env.unwrapped.max_episode_steps
    timing = Timing(
        steps_per_s=round(steps_per_s, 1),
        wall_steps_per_s=round(steps / stepping.wall, 1),
        reset_s=round(reset_s, 4),
        expert_episode_s=round(whole.cpu / len(seeds), 4),
        expert_successes=successes,
        episodes=len(seeds),
        eval_300_s=round(EVAL_EPISODES * (reset_s + max_steps / steps_per_s), 1),
    )
    return timing, max_steps, env.unwrapped.control_hz


def measure(embodiment: str, task: str, episodes: int) -> TaskThroughput:
    seeds = range(episodes)
    state, max_steps, control_hz = time_expert(embodiment, task, "state", seeds)
    rgb, _, _ = time_expert(embodiment, task, "rgb", seeds)
    return TaskThroughput(embodiment, task, control_hz, max_steps, state, rgb)


def _verdict(seconds: float, target: float) -> str:
    return f"{seconds / 60:5.1f} min {'ok' if seconds <= target else 'OVER'}"


def print_table(results: list[TaskThroughput]) -> None:
    header = (
        f"{'embodiment/task':<32} {'state st/s':>10} {'rgb st/s':>9} {'frames/s':>9} {'reset ms':>9} "
        f"{'expert ep s':>11} {'expert ok':>9}  {'300 ep state (<=3)':>18}  {'300 ep rgb (<=10)':>17}"
    )
    print(header)
    print("-" * len(header))
    for r in results:
        print(
            f"{r.embodiment + '/' + r.task:<32} {r.state.steps_per_s:>10.0f} {r.rgb.steps_per_s:>9.0f} "
            f"{r.rgb_frames_per_s:>9.0f} {1000 * r.state.reset_s:>9.0f} {r.state.expert_episode_s:>11.2f} "
            f"{r.state.expert_successes:>4}/{r.state.episodes:<4}  {_verdict(r.state.eval_300_s, TARGET_STATE_S):>18}  "
            f"{_verdict(r.rgb.eval_300_s, TARGET_RGB_S):>17}"
        )
    print(
        f"\n300 episodes = 300 x (reset + time-limit steps / steps/s): every episode runs to its time limit, "
        f"policy inference excluded; CPU time of one core, {IMAGE_SIZE}x{IMAGE_SIZE} cameras."
    )


def main() -> None:
    from morphformer.sim.tasks import TASKS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3, help="expert episodes per task and obs mode")
    parser.add_argument("--task", action="append", help="embodiment/task to measure (repeatable; default all)")
    parser.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = parser.parse_args()
    pairs = [tuple(name.split("/", 1)) for name in args.task] if args.task else sorted(TASKS)
    results = [measure(embodiment, task, args.episodes) for embodiment, task in pairs]
    print_table(results)
    if args.json:
        report = {
            "image_size": IMAGE_SIZE,
            "eval_episodes": EVAL_EPISODES,
            "targets_s": {"state": TARGET_STATE_S, "rgb": TARGET_RGB_S},
            "tasks": [{**asdict(r), "rgb_frames_per_s": r.rgb_frames_per_s} for r in results],
            "all_within_targets": all(
                r.state.eval_300_s <= TARGET_STATE_S and r.rgb.eval_300_s <= TARGET_RGB_S for r in results
            ),
        }
        print(json.dumps(report))


if __name__ == "__main__":
    main()
