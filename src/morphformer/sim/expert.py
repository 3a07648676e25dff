"""Scripted experts: damped-least-squares IK on MuJoCo's site Jacobians plus a pick-and-place
state machine (approach, descend, grasp, lift, carry, lower, release, retreat).

The expert reads privileged state (object and container poses) from the env it was given and
returns absolute joint targets (`act`), or actions in the env's action mode (`action`). Grasps
hold by contact and friction only: the gripper closes past the object so its position actuator
squeezes. Where the rig names a `grasp_yaw` (the Panda) the grasp yaw is a continuous function of
the object's yaw (`grasp_yaw`); the per-seed noise (grasp and place offsets of a few mm, hover and
carry heights within 5 mm) is small: nearby scenes get nearby demonstrations. A bimanual robot
uses the arm nearest the object and the target (or the one IK reaches the task poses with) and
moves the other to its idle posture.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from morphformer.errors import SimError
from morphformer.sim.env import PickPlaceEnv, make_env
from morphformer.sim.ik import DlsIk, cross
from morphformer.sim.tasks import ObjectKind


@dataclass(frozen=True)
class ExpertNoise:
    """Seeded variation of one demonstration (metres; speed: a factor on `RobotRig.speed`). Kept
    small: what a policy cannot observe (how fast, how high) it can only average over."""

    grasp_xy: float = 0.004
    place_xy: float = 0.01
    heights: float = 0.005
    speed: tuple[float, float] = (1.0, 1.0)


def grasp_period(kind: ObjectKind) -> float | None:
    """rad between the closing yaws that grasp the object across its narrow side (boxes: 90 deg,
    lying capsules: 180 deg); None when any yaw grasps (round objects)."""
    if kind.shape == "box":
        return np.pi / 2
    if kind.lying:  # capsule/cylinder axis along the body's y: close across it (body x)
        return np.pi
    return None


def grasp_yaw(kind: ObjectKind, yaw: float, reference: float) -> float | None:
    """World yaw of the closing axis that grasps an object at `yaw`: of its symmetric grasps the
    nearest `reference` (None: round, any yaw). Continuous in `yaw` while the object's yaw stays
    within half a period of the reference (`Task.obj_yaw`)."""
    period = grasp_period(kind)
    if period is None:
        return None
    return float(reference + (yaw - reference + period / 2) % period - period / 2)


def grasp_options(kind: ObjectKind, yaw: float, reference: float | None, current: float) -> list[float | None]:
    """Closing yaws the expert considers: the one nearest the rig's `reference`; with no reference
    every symmetric grasp, nearest the hand's `current` yaw first (IK reachability picks one)."""
    period = grasp_period(kind)
    if period is None or reference is not None:
        return [None if period is None else grasp_yaw(kind, yaw, reference)]
    options = [yaw + k * period for k in range(round(2 * np.pi / period))]
    return sorted(options, key=lambda y: abs(np.angle(np.exp(1j * (y - current)))))


def _yaw_of(xmat: np.ndarray) -> float:
    return float(np.arctan2(xmat[3], xmat[0]))


class PickPlaceExpert:
    """`act(obs) -> [J]` joint targets; replans whenever the env starts a new episode."""

    PHASES = ("approach", "descend", "close", "lift", "carry", "lower", "release", "retreat", "done")
    # phase -> (waypoint: index into _poses(), gripper closed, seconds to wait there)
    PHASE_POSE: ClassVar[dict[str, tuple[int, bool, float]]] = {
        "approach": (1, False, 0.0),
        "descend": (0, False, 0.0),
        "close": (0, True, 0.7),
        "lift": (2, True, 0.0),
        "carry": (3, True, 0.0),
        "lower": (4, True, 0.0),
        "release": (4, False, 0.6),
        "retreat": (3, False, 0.0),
        "done": (3, False, np.inf),
    }

    def __init__(self, env: PickPlaceEnv, seed: int, noise: ExpertNoise = ExpertNoise()):
        self.env = env
        self.rng = np.random.default_rng(seed)
        self.noise = noise
        self._episode = -1

    # --- planning ---------------------------------------------------------------------------------
    def _start_episode(self) -> None:
        env, rng, noise = self.env, self.rng, self.noise
        self._episode = env.episode
        self.home = env.home_position()
        self.command = self.home.copy()
        self.speed = float(rng.uniform(*noise.speed)) * env.rig.speed  # m/s of the TCP setpoint
        self.grasp_offset = np.append(rng.uniform(-noise.grasp_xy, noise.grasp_xy, 2), rng.uniform(-0.003, 0.003))
        self.place_offset = np.append(rng.uniform(-noise.place_xy, noise.place_xy, 2), 0.0)
        self.hover = env.rig.hover + float(rng.uniform(0, noise.heights))
        self.carry_extra = float(rng.uniform(0, noise.heights))
        self.attempts = 0
        # The arm nearest the object and the target together, unless IK reaches the task poses
        # clearly better with another (a bimanual robot's other arm goes to its idle posture).
        tcps = [env.data.site_xpos[env.model.site(f"tcp{i}").id][:2] for i in range(len(env.rig.arms))]
        obj_xy, (lo, hi) = env.object_centre()[:2], env.target_region()
        target_xy = (lo[:2] + hi[:2]) / 2
        order = np.argsort([np.linalg.norm(tcp - obj_xy) + np.linalg.norm(tcp - target_xy) for tcp in tcps])
        scores = []
        for index in order:
            self._use_arm(int(index))
            scores.append(self._plan_grasp())
            if scores[-1] < 0.02:
                return
        self._use_arm(int(order[int(np.argmin(scores))]))
        self._plan_grasp()

    def _use_arm(self, index: int) -> None:
        env = self.env
        self.arm_index, self.arm = index, env.rig.arms[index]
        self.ik = DlsIk(env.model, self.arm, f"tcp{index}", env.rig.ik_range, env.rig.link_clearance)
        names = env.embodiment.joint_names
        self.arm_idx = np.array([names.index(j) for j in self.arm.joints])
        self.gripper_idx = names.index(self.arm.gripper)
        self.command = self.home.copy()
        self.setpoint = env.data.site_xpos[self.ik.site].copy()
        # Other arms (bimanual robots) move to their idle posture, out of the working arm's way.
        self.idle_idx = np.array(
            [i for other in env.rig.arms if other is not self.arm for i in (names.index(j) for j in other.joints)], int
        )
        self.idle_target = np.array([env.rig.idle.get(names[i], self.home[i]) for i in self.idle_idx])

    def _plan_grasp(self) -> float:
        """The waypoints (`_poses`) for the object where it lies now, the grasp direction and tilt;
        returns the IK error (m) of the worst-reached waypoint."""
        env = self.env
        kind = env.task.obj
        body = env.model.body("object").id
        centre = env.object_centre()
        scale = env.layout.obj.scale
        half_h = kind.half_height(scale)
        # Grasp tall objects below their top, others through their centre, never below the fingers' reach.
        grasp_z = centre[2] + (half_h - 0.03 if half_h > 0.035 else 0.0)
        self.grasp = np.array([centre[0], centre[1], max(grasp_z, env.rig.min_grasp_height)]) + self.grasp_offset
        self.hold_offset = centre[2] - self.grasp[2]  # object centre below (+) / above the TCP
        frame = env.data.site_xmat[self.ik.site].reshape(3, 3) @ self.ik.local
        current = np.arctan2(frame[1, 1], frame[0, 1])
        yaws = grasp_options(kind, _yaw_of(env.data.xmat[body]), env.rig.grasp_yaw, current)
        lo, hi = env.target_region()
        container = env.task.container
        wall_top = container.floor_thickness + container.wall_height * env.layout.container.scale
        self.carry_z = wall_top + 2 * half_h + env.rig.clearance + self.carry_extra
        self.drop = np.append((lo[:2] + hi[:2]) / 2 + self.place_offset[:2], lo[2] + half_h + 0.02)
        self._set_hold(np.array([0.0, 0.0, self.hold_offset]))
        score = self._choose_grasp(yaws)
        self.phase, self.phase_steps = 0, 0
        return score

    def _choose_grasp(self, yaws: list[float | None]) -> float:
        """Of the closing yaws (`grasp_options`, None: free) and the rig's approach tilts, the pair
        whose waypoints (`_poses`) IK reaches best (from the current command or from home, and from
        the previous waypoint's solution: the path's next pose lies near it), the earlier on ties.
        Keeps those poses' solutions as IK seeds for the phases (joint limits make local minima).
        Returns the worst waypoint's error (m)."""
        arm = self.arm_idx
        options = [(yaw, tilt) for tilt in self.env.rig.approach_tilts for yaw in yaws]
        starts = (
            [self.home[arm]] if np.allclose(self.command[arm], self.home[arm]) else [self.command[arm], self.home[arm]]
        )
        scored, best = [], np.inf
        for rank, (yaw, tilt) in enumerate(options):
            self.closing = None if yaw is None else np.array([np.cos(yaw), np.sin(yaw), 0.0])
            self.tilt = tilt
            error, seeds = 0.0, []
            for pose in self._poses():
                approach = self._approach(pose)
                rest, tries = self.home[arm], starts + seeds[-1:]
                solutions = [self.ik.solve(q, pose, approach, self.closing, rest, iterations=25) for q in tries]
                errors = [self.ik.error(q, pose, approach, self.closing) for q in solutions]
                error = max(error, min(errors))
                seeds.append(solutions[int(np.argmin(errors))])
                if round(error, 2) > best:  # already worse than a complete option
                    break
            else:
                scored.append((round(error, 2), rank, yaw, tilt, seeds))
                best = min(best, round(error, 2))
        score, _, yaw, self.tilt, self.ik_seeds = min(scored, key=lambda item: item[:2])
        self.closing = None if yaw is None else np.array([np.cos(yaw), np.sin(yaw), 0.0])
        return score

    def _poses(self) -> tuple[np.ndarray, ...]:
        """TCP waypoints: grasp, hover (above the grasp), lifted, carried (above the place), place."""
        return (
            self.grasp,
            self.grasp + [0.0, 0.0, self.hover],
            np.append(self.grasp[:2], self.carry_z),
            np.append(self.place[:2], self.carry_z),
            self.place,
        )

    def _set_hold(self, hold: np.ndarray) -> None:
        """Object centre minus TCP while held: the TCP's place target puts the object at `drop`."""
        self.hold = hold
        self.place = self.drop - hold

    def _approach(self, point: np.ndarray) -> np.ndarray:
        """Down, leaning `self.tilt` away from the robot base: radially when the closing axis is
        free (what a 5-DoF arm can do), else in the vertical plane across the closing axis."""
        radial = np.append(point[:2] - np.asarray(self.env.rig.base_pos[:2]), 0.0)
        lean = radial if self.closing is None else cross(np.array([0.0, 0.0, 1.0]), self.closing)
        lean = lean * np.sign(lean @ radial or 1.0) / max(np.linalg.norm(lean), 1e-6)
        return np.sin(self.tilt) * lean + np.array([0.0, 0.0, -np.cos(self.tilt)])

    # --- acting -----------------------------------------------------------------------------------
    def action(self, obs: dict) -> np.ndarray:
        """[J] float32 action in the env's action mode (`act`'s targets through `command_to_action`)."""
        return self.env.command_to_action(self.act(obs)).astype(np.float32)

    def act(self, obs: dict) -> np.ndarray:
        """[J] float32 absolute joint targets, whatever the env's action mode."""
        if self.env.episode != self._episode:
            self._start_episode()
        env = self.env
        phase = self.PHASES[self.phase]
        tcp = self.ik.tcp(env.data)
        pose_index, gripper_closed, wait = self.PHASE_POSE[phase]
        waypoint = self._poses()[pose_index]
        step = self.speed / env.control_hz
        delta = waypoint - self.setpoint
        dist = np.linalg.norm(delta)
        self.setpoint = waypoint.copy() if dist <= step else self.setpoint + delta * (step / dist)
        # IK warm-started from the last command (smooth) and from the planned solution of this
        # phase's waypoint (stays on the planned branch: the warm start can drift into a
        # joint-limit local minimum); the better wins.
        arm, approach = self.arm_idx, self._approach(self.setpoint)
        seed = self.ik_seeds[pose_index]
        solutions = [
            self.ik.solve(start, self.setpoint, approach, self.closing, self.home[arm])
            for start in (self.command[arm], seed)
        ]
        errors = [self.ik.error(q, self.setpoint, approach, self.closing) for q in solutions]
        q = solutions[1] if errors[1] < errors[0] - 0.002 else solutions[0]
        max_step = self.env.rig.max_joint_speed / self.env.control_hz  # no jumps when IK restarts
        self.command[arm] += np.clip(q - self.command[arm], -max_step, max_step)
        idle = self.idle_idx
        self.command[idle] += np.clip(self.idle_target - self.command[idle], -max_step, max_step)
        self.command[self.gripper_idx] = self.arm.gripper_closed if gripper_closed else self.arm.gripper_open
        self.phase_steps += 1
        if phase in ("carry", "lower") and self._dropped(tcp) and self.attempts < 3:
            self.attempts += 1  # slipped out on the way: go back for it
            self._plan_grasp()
            return self.command.astype(np.float32)
        elapsed = self.phase_steps / env.control_hz
        reached = dist <= step and np.linalg.norm(tcp - waypoint) < 0.015
        if (reached and elapsed >= wait) or (wait and elapsed >= wait) or elapsed > 2.5:
            self._advance(phase)
        return self.command.astype(np.float32)

    def _dropped(self, tcp: np.ndarray) -> bool:
        return bool(np.linalg.norm(self.env.object_centre() - tcp) > np.linalg.norm(self.hold) + 0.04)

    def _advance(self, phase: str) -> None:
        if phase == "lift":
            centre = self.env.object_centre()
            if centre[2] < self.grasp[2] + self.hold_offset + 0.03:
                self.attempts += 1  # the object did not come along: open and try again from above
                if self.attempts <= 3:
                    self._plan_grasp()
                    return
            self._set_hold(centre - self.ik.tcp(self.env.data))
        self.phase = min(self.phase + 1, len(self.PHASES) - 1)
        self.phase_steps = 0


def make_expert(env, seed: int) -> PickPlaceExpert:
    """The scripted expert for `env` (a `PickPlaceEnv`, possibly wrapped)."""
    base = getattr(env, "unwrapped", env)
    if not isinstance(base, PickPlaceEnv):
        raise SimError(f"make_expert needs a morphformer PickPlace env, got {type(base).__name__}")
    if not base.rig.arms:
        raise SimError(f"embodiment {base.embodiment.name!r} has no scripted expert (its rig names no arm)")
    if base.data is None:
        base.reset(seed=seed)
    return PickPlaceExpert(base, seed)


def run_expert_episode(env: PickPlaceEnv, seed: int) -> dict:
    """One seeded expert episode; returns the final info (success, time_to_success, ...)."""
    obs, info = env.reset(seed=seed)
    expert = make_expert(env, seed)
    while True:
        obs, _, terminated, truncated, info = env.step(expert.action(obs))
        if terminated or truncated:
            return info


def measure_expert(embodiment, task: str, seeds) -> dict:
    """Expert success over `seeds` in state mode: counts, rate, mean time-to-success, failed seeds."""
    env = make_env(embodiment, task, obs_mode="state")
    infos = {seed: run_expert_episode(env, seed) for seed in seeds}
    times = [info["time_to_success"] for info in infos.values() if info["success"]]
    return {
        "embodiment": env.embodiment.name,
        "task": task,
        "episodes": len(infos),
        "successes": len(times),
        "success_rate": len(times) / len(infos),
        "mean_time_to_success": float(np.mean(times)) if times else float("nan"),
        "failed_seeds": [seed for seed, info in infos.items() if not info["success"]],
    }
