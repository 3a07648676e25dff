"""A two-joint planar reacher: a tiny gymnasium env with conventions of its own, its URDF and a
scripted controller's recordings, for the tests and docs/guide/own-robot.md ("your robot").

Observation: `{"joints": [2] float32 joint angles (rad), "goal": [2] float32 goal position (m),
"camera": [32, 32, 3] uint8 top view}`. Action: [2] joint increments (rad), clipped to
+-MAX_STEP. `info["reached"]`: the fingertip is within TOLERANCE of the goal. The env never
terminates; its registration truncates episodes at EPISODE_STEPS.

    python -m morphformer.testing.reacher example/ --episodes 8   # reacher.urdf + recordings/*.npz
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium
import numpy as np
from gymnasium import spaces

ENV_ID = "morphformer_testing/Reacher2-v0"
JOINTS = ("shoulder", "elbow")
LINKS = (0.1, 0.1)  # m, upper arm and forearm
LIMITS = ((-np.pi, np.pi), (-2.7, 2.7))  # rad
MAX_STEP = 0.2  # rad per step
TOLERANCE = 0.02  # m
EPISODE_STEPS = 30
IMAGE_SIZE = 32
TASK = "reach the goal"


class Reacher2(gymnasium.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012 (gymnasium's)

    def __init__(self, render_mode: str | None = "rgb_array"):
        self.render_mode = render_mode
        self.low, self.high = np.array(LIMITS, np.float32).T
        self.action_space = spaces.Box(-MAX_STEP, MAX_STEP, (2,), np.float32)
        self.observation_space = spaces.Dict(
            {
                "joints": spaces.Box(self.low, self.high, (2,), np.float32),
                "goal": spaces.Box(-0.2, 0.2, (2,), np.float32),
                "camera": spaces.Box(0, 255, (IMAGE_SIZE, IMAGE_SIZE, 3), np.uint8),
            }
        )

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        radius, angle = self.np_random.uniform(0.06, 0.18), self.np_random.uniform(-np.pi, np.pi)
        self.goal = np.array([radius * np.cos(angle), radius * np.sin(angle)], np.float32)
        self.joints = self.np_random.uniform(-0.5, 0.5, 2).astype(np.float32)
        return self._observation(), self._info()

    def step(self, action):
        step = np.clip(np.asarray(action, np.float32).reshape(2), -MAX_STEP, MAX_STEP)
        self.joints = np.clip(self.joints + step, self.low, self.high).astype(np.float32)
        return self._observation(), 0.0, False, False, self._info()

    def fingertip(self) -> np.ndarray:
        """[2] fingertip position (m) by forward kinematics."""
        return elbow_and_tip(self.joints)[1]

    def render(self) -> np.ndarray:
        return self._observation()["camera"]

    def _info(self) -> dict:
        return {"reached": bool(np.linalg.norm(self.fingertip() - self.goal) < TOLERANCE)}

    def _observation(self) -> dict:
        image = np.zeros((IMAGE_SIZE, IMAGE_SIZE, 3), np.uint8)
        elbow, tip = elbow_and_tip(self.joints)
        for point, colour in ((self.goal, (255, 0, 0)), (elbow, (0, 0, 255)), (tip, (0, 255, 0))):
            row, col = np.clip(((np.asarray(point) + 0.2) / 0.4 * IMAGE_SIZE).astype(int), 0, IMAGE_SIZE - 2)
            image[row : row + 2, col : col + 2] = colour
        return {"joints": self.joints.copy(), "goal": self.goal.copy(), "camera": image}


def elbow_and_tip(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    shoulder, elbow = float(joints[0]), float(joints[0] + joints[1])
    elbow_point = LINKS[0] * np.array([np.cos(shoulder), np.sin(shoulder)])
    return elbow_point, elbow_point + LINKS[1] * np.array([np.cos(elbow), np.sin(elbow)])


def goal_joints(goal: np.ndarray) -> np.ndarray:
    """[2] joint angles that put the fingertip on `goal` (inverse kinematics, elbow positive)."""
    (l1, l2), (x, y) = LINKS, goal
    elbow = np.arccos(np.clip((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1))
    shoulder = np.arctan2(y, x) - np.arctan2(l2 * np.sin(elbow), l1 + l2 * np.cos(elbow))
    return np.array([(shoulder + np.pi) % (2 * np.pi) - np.pi, elbow], np.float32)


def expert_step(obs: dict) -> np.ndarray:
    """The scripted controller: [2] joint increments towards the goal's joint angles."""
    return np.clip(goal_joints(obs["goal"]) - obs["joints"], -MAX_STEP, MAX_STEP).astype(np.float32)


def urdf_text() -> str:
    """The reacher's URDF: base -> shoulder (z) -> upper arm -> elbow (z) -> forearm."""
    inertial = (
        '<inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>'
    )
    links = "".join(f'<link name="{name}">{inertial}</link>' for name in ("base", "upper_arm", "forearm"))
    joints = "".join(
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{offset} 0 0"/><axis xyz="0 0 1"/>'
        f'<limit lower="{low}" upper="{high}" effort="1" velocity="2"/></joint>'
        for name, parent, child, offset, (low, high) in zip(
            JOINTS, ("base", "upper_arm"), ("upper_arm", "forearm"), (0.0, LINKS[0]), LIMITS, strict=True
        )
    )
    return f'<?xml version="1.0"?>\n<robot name="reacher2">{links}{joints}</robot>\n'


def record_episode(seed: int) -> dict[str, np.ndarray]:
    """One scripted episode as the arrays `morphformer import` reads: state [T, 2], action [T, 2]
    (absolute joint targets: state + the increment stepped), environment_state [T, 2] (the goal),
    images.camera [T, 32, 32, 3], task."""
    env = Reacher2()
    obs, info = env.reset(seed=seed)
    rows: dict[str, list] = {"state": [], "action": [], "environment_state": [], "images.camera": []}
    for _ in range(EPISODE_STEPS):
        step = expert_step(obs)
        for key, value in zip(rows, (obs["joints"], obs["joints"] + step, obs["goal"], obs["camera"]), strict=True):
            rows[key].append(value)
        obs, _, _, _, info = env.step(step)
        if info["reached"]:
            break
    return {**{key: np.stack(values) for key, values in rows.items()}, "task": np.array(TASK)}


def write_example(out: Path, episodes: int = 8, seed: int = 1000) -> Path:
    """`out`/reacher.urdf and `out`/recordings/episode_NNN.npz (seeds seed, seed+1, ...)."""
    out = Path(out)
    (out / "recordings").mkdir(parents=True, exist_ok=True)
    (out / "reacher.urdf").write_text(urdf_text())
    for i in range(episodes):
        np.savez(out / "recordings" / f"episode_{i:03d}.npz", **record_episode(seed + i))
    return out


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point=Reacher2, max_episode_steps=EPISODE_STEPS, disable_env_checker=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="write the reacher's URDF and scripted recordings")
    parser.add_argument("out", type=Path)
    parser.add_argument("--episodes", type=int, default=8)
    args = parser.parse_args()
    print(f"wrote {write_example(args.out, args.episodes)}: reacher.urdf, recordings/ ({args.episodes} episodes)")
