"""Damped-least-squares IK on a MuJoCo site (the scripted experts' and the derived rigs' solver)."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import mujoco
import numpy as np

from morphformer.sim.robots import Arm


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product (np.cross's generality costs more than the IK itself)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def rotation(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """[3, 3] columns (approach, closing, approach x closing): a frame fixed by two axes."""
    return np.stack([approach, closing, cross(approach, closing)], axis=1)


class DlsIk:
    """Damped least squares on one arm's TCP site: position plus approach (and optionally closing)
    axis alignment, pulled gently towards a rest posture, clipped to the joint limits."""

    def __init__(
        self,
        model: mujoco.MjModel,
        arm: Arm,
        site: str,
        ik_range: Mapping[str, tuple[float, float]] = MappingProxyType({}),
        link_clearance: Mapping[str, float] = MappingProxyType({}),
        damping: float = 0.02,
        posture: float = 0.1,
    ):
        """ik_range: joint -> the part of its range IK keeps to; link_clearance: link -> lowest z
        of its origin (`RobotRig`'s fields of these names)."""
        self.model = model
        self.data = mujoco.MjData(model)
        self.site = self.model.site(site).id
        joints = [self.model.joint(name) for name in arm.joints]
        self.qpos_adr = np.array([self.model.jnt_qposadr[j.id] for j in joints])
        self.dof_adr = np.array([self.model.jnt_dofadr[j.id] for j in joints])
        ranges = [ik_range.get(name, self.model.jnt_range[j.id]) for name, j in zip(arm.joints, joints, strict=True)]
        self.lower, self.upper = np.array(ranges, float).T
        self.local = rotation(np.asarray(arm.approach, float), np.asarray(arm.closing, float))
        moved = {self.model.jnt_bodyid[j.id] for j in joints}
        self.clearance = [  # (body, lowest z) of this arm's links that must stay above the table
            (self.model.body(name).id, z) for name, z in link_clearance.items() if self.model.body(name).id in moved
        ]
        self.damping, self.posture = damping, posture
        self._jacp, self._jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        self._damp, self._eye = damping**2 * np.eye(6), np.eye(len(joints))

    def tcp(self, data: mujoco.MjData) -> np.ndarray:
        return data.site_xpos[self.site].copy()

    def error(self, q: np.ndarray, pos: np.ndarray, approach: np.ndarray, closing: np.ndarray | None) -> float:
        """Position error (m) plus 0.05 m per unit of axis misalignment at joint positions `q`, plus
        how far (m) any `RobotRig.link_clearance` link dips below its height (the IK cannot see the table)."""
        self.data.qpos[self.qpos_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        frame = self.data.site_xmat[self.site].reshape(3, 3) @ self.local
        err = np.linalg.norm(self.data.site_xpos[self.site] - pos) + 0.05 * np.linalg.norm(frame[:, 0] - approach)
        err += sum(max(0.0, z - self.data.xpos[body, 2]) for body, z in self.clearance)
        return float(err + (0.05 * np.linalg.norm(frame[:, 1] - closing) if closing is not None else 0.0))

    def solve(
        self,
        q: np.ndarray,
        pos: np.ndarray,
        approach: np.ndarray,
        closing: np.ndarray | None,
        rest: np.ndarray,
        iterations: int = 8,
    ) -> np.ndarray:
        """Arm joint positions bringing the TCP to `pos` with the approach axis along `approach`
        (and the closing axis along `closing` unless None), starting from `q`."""
        target = rotation(approach, closing if closing is not None else np.zeros(3))
        q = q.copy()
        for _ in range(iterations):
            self.data.qpos[self.qpos_adr] = q
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_comPos(self.model, self.data)
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.site)
            frame = self.data.site_xmat[self.site].reshape(3, 3) @ self.local
            rot_err = cross(frame[:, 0], target[:, 0])
            if closing is not None:
                rot_err = rot_err + cross(frame[:, 1], target[:, 1])
            err = np.concatenate([pos - self.data.site_xpos[self.site], 0.3 * rot_err])
            jac = np.concatenate([self._jacp[:, self.dof_adr], 0.3 * self._jacr[:, self.dof_adr]])
            solved = np.linalg.solve(jac @ jac.T + self._damp, np.column_stack([err, jac]))
            dq = jac.T @ solved[:, 0]
            nullspace = self._eye - jac.T @ solved[:, 1:]  # posture only where the task leaves freedom
            dq += nullspace @ (self.posture * (rest - q))
            q = np.clip(q + np.clip(dq, -0.3, 0.3), self.lower, self.upper)
        return q
