"""Success: the object's AABB centre inside the target AABB for a dwell time while its speed
stays under a threshold (docs/design/sim.md, "Success"). Checked once per control step, on simulated time."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class SuccessCriterion:
    dwell: float = 0.5  # s the condition must hold without interruption
    max_speed: float = 0.05  # m/s, linear speed of the object's body


def body_aabb_centre(model: mujoco.MjModel, data: mujoco.MjData, body_id: int) -> np.ndarray:
    """[3] centre of the world-frame AABB of the body's geoms (from their local AABBs)."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    start, count = model.body_geomadr[body_id], model.body_geomnum[body_id]
    for g in range(start, start + count):
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        corners = (centre + signs * half) @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        lo, hi = np.minimum(lo, corners.min(0)), np.maximum(hi, corners.max(0))
    return (lo + hi) / 2


def inside(point: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    return bool(np.all(point >= lo) and np.all(point <= hi))


class SuccessTracker:
    """Feeds on (inside, speed, time) once per control step; latches success and its time."""

    def __init__(self, criterion: SuccessCriterion = SuccessCriterion()):
        self.criterion = criterion
        self.reset()

    def reset(self) -> None:
        self.success = False
        self.time_to_success: float | None = None
        self._held_since: float | None = None

    def update(self, is_inside: bool, speed: float, time: float) -> bool:
        if self.success:
            return True
        if is_inside and speed < self.criterion.max_speed:
            self._held_since = time if self._held_since is None else self._held_since
            if time - self._held_since >= self.criterion.dwell - 1e-9:
                self.success, self.time_to_success = True, time
        else:
            self._held_since = None
        return self.success


def distance_to_box(point: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Euclidean distance from a point to an axis-aligned box, 0 inside it."""
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - point, point - hi))))


class ProgressTracker:
    """How far an episode got, for the trials that do not succeed (success says nothing about
    them): the object's highest lift above its starting height (m) and its closest approach to
    the target region (m, 0 = it was inside), beside where it started from. Fed once per control
    step, like `SuccessTracker`."""

    def reset(self, centre: np.ndarray, region: tuple[np.ndarray, np.ndarray]) -> None:
        self._start_height = float(centre[2])
        self.max_lift = 0.0
        self.start_target_distance = self.min_target_distance = distance_to_box(centre, *region)

    def update(self, centre: np.ndarray, region: tuple[np.ndarray, np.ndarray]) -> None:
        self.max_lift = max(self.max_lift, float(centre[2]) - self._start_height)
        self.min_target_distance = min(self.min_target_distance, distance_to_box(centre, *region))
