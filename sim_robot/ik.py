"""Inverse kinematics for the arm by damped least squares on MuJoCo site Jacobians.

Small pieces, each testable: a pose error, one damped step, and a solver that only accepts steps that lower
the weighted error (Levenberg-Marquardt style), so the error decreases monotonically on every solve.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np


def rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Axis-angle vector (world frame) that rotates `current` onto `target` (both 3x3)."""
    r = target @ current.T
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, r.reshape(-1))
    vel = np.empty(3)
    mujoco.mju_quat2Vel(vel, quat, 1.0)
    return vel


def pose_error(pos: np.ndarray, mat: np.ndarray, target_pos: np.ndarray, target_mat: np.ndarray | None) -> np.ndarray:
    """6-vector (position error [m], rotation error [rad]); rotation part zero when target_mat is None."""
    rot = np.zeros(3) if target_mat is None else rotation_error(mat, target_mat)
    return np.concatenate([np.asarray(target_pos) - pos, rot])


def dls_step(jac: np.ndarray, err: np.ndarray, damping: float) -> np.ndarray:
    """dq = J^T (J J^T + lambda^2 I)^-1 err."""
    jjt = jac @ jac.T
    return jac.T @ np.linalg.solve(jjt + damping**2 * np.eye(jjt.shape[0]), err)


@dataclass
class IKResult:
    q: np.ndarray
    pos_error: float  # [m]
    rot_error: float  # [rad]
    iterations: int
    history: list[float] = field(default_factory=list)  # weighted error after each accepted step

    @property
    def converged(self) -> bool:
        return self.pos_error < 0.005 and self.rot_error < np.deg2rad(3.0)


class ArmIK:
    """IK for the grasp site over a subset of joints, on a private MjData so the simulation is untouched."""

    def __init__(self, model: mujoco.MjModel, site: str, joints: list[str], rot_weight: float = 0.3) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.site = model.site(site).id
        ids = [model.joint(j).id for j in joints]
        self.qadr = np.array([model.jnt_qposadr[i] for i in ids])
        self.dadr = np.array([model.jnt_dofadr[i] for i in ids])
        self.lower = model.jnt_range[ids, 0].copy()
        self.upper = model.jnt_range[ids, 1].copy()
        self.rot_weight = rot_weight
        self._jp = np.zeros((3, model.nv))
        self._jr = np.zeros((3, model.nv))

    def site_pose(self, q: np.ndarray, qpos: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        if qpos is not None:
            self.data.qpos[:] = qpos
        self.data.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        return self.data.site_xpos[self.site].copy(), self.data.site_xmat[self.site].reshape(3, 3).copy()

    def jacobian(self) -> np.ndarray:
        mujoco.mj_jacSite(self.model, self.data, self._jp, self._jr, self.site)
        return np.vstack([self._jp[:, self.dadr], self._jr[:, self.dadr]])

    def _weighted(self, err: np.ndarray) -> np.ndarray:
        return np.concatenate([err[:3], self.rot_weight * err[3:]])

    def solve(
        self,
        target_pos: np.ndarray,
        target_mat: np.ndarray | None,
        q0: np.ndarray,
        *,
        qpos: np.ndarray | None = None,
        posture: np.ndarray | None = None,
        posture_gain: float = 0.05,
        iterations: int = 60,
        damping: float = 0.05,
        max_step: float = 0.25,
        tol_pos: float = 1e-3,
        tol_rot: float = np.deg2rad(0.5),
    ) -> IKResult:
        """Joint values near `q0` that put the site at the target; steps that raise the error are refused."""
        q = np.clip(np.asarray(q0, dtype=np.float64).copy(), self.lower, self.upper)
        pos, mat = self.site_pose(q, qpos)
        err = pose_error(pos, mat, target_pos, target_mat)
        cost = float(np.linalg.norm(self._weighted(err)))
        history = [cost]
        lam = damping
        it = 0
        for it in range(1, iterations + 1):
            if np.linalg.norm(err[:3]) < tol_pos and np.linalg.norm(err[3:]) < tol_rot:
                break
            jac = self.jacobian()
            w = np.ones(6) if target_mat is not None else np.array([1, 1, 1, 0, 0, 0.0])
            w[3:] *= self.rot_weight
            jw = jac * w[:, None]
            dq = dls_step(jw, self._weighted(err) * (w > 0), lam)
            if posture is not None:
                # Null-space pull towards a comfortable posture keeps the redundant DoF away from limits.
                pinv = jw.T @ np.linalg.solve(jw @ jw.T + lam**2 * np.eye(6), np.eye(6))
                dq += (np.eye(len(q)) - pinv @ jw) @ (posture_gain * (posture - q))
            scale = np.max(np.abs(dq)) / max_step
            if scale > 1.0:
                dq /= scale
            q_new = np.clip(q + dq, self.lower, self.upper)
            pos_n, mat_n = self.site_pose(q_new)
            err_n = pose_error(pos_n, mat_n, target_pos, target_mat)
            cost_n = float(np.linalg.norm(self._weighted(err_n)))
            if cost_n < cost:
                q, err, cost = q_new, err_n, cost_n
                history.append(cost)
                lam = max(lam * 0.7, 1e-3)
            else:
                lam *= 3.0
                self.site_pose(q)  # restore the kinematics for the next Jacobian
                if lam > 10.0:
                    break
        return IKResult(q=q, pos_error=float(np.linalg.norm(err[:3])), rot_error=float(np.linalg.norm(err[3:])),
                        iterations=it, history=history)
