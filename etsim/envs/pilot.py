"""The pilot: steers the camera rig along the scene's trajectory using the *estimated* pose.

Closed loop, per tracking step ``t_k -> t_{k+1}``: the waypoint is the scene trajectory's pose at
``t_{k+1}``; the pilot computes the motion that would take the camera there from where it believes it is,
``D = inv(T_est_k) @ T_ref(t_{k+1})`` (clipped to the speed limits), and applies that body-frame motion to
the true rig pose, ``T_true(t_{k+1}) = T_true_k @ D``. With a perfect estimate the rig follows the
reference exactly; an estimation error moves the real camera off it. Open loop replays the trajectory.

That law corrects the whole estimated offset in one step (deadbeat, ``correction_time_s: 0``): a VO
correction of 2 cm or 1 deg becomes a 4 ms lunge of the rig, which no rig with inertia makes, and an
agent fitted every few steps has its rig commanded at the speed caps most of the time
(docs/experiments.md). With ``correction_time_s`` ``tau > 0``
the pilot instead flies the reference's own step ``inv(T_ref(t_k)) @ T_ref(t_{k+1})`` from where it
believes it is, plus the share ``1 - exp(-dt / tau)`` of the estimated offset ``inv(T_est_k) @ T_ref(t_k)``:
a first-order lag, so a constant estimation error still moves the real camera by that error, over a few
``tau``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from etsim.envs.config import PilotConfig
from etsim.geometry import invert_pose, make_pose
from etsim.scene.trajectory import Trajectory


class StepMotion(Trajectory):
    """The rig over one step: from ``T_start`` at ``t0``, a constant twist to ``T_start @ D`` at ``t0 + dt``.

    ``T(t) = T_start @ [exp(s r) | s t_D]`` with ``s = (t - t0) / dt`` and ``r`` the rotation vector of ``D``:
    constant world-frame velocity ``R_start t_D / dt`` and angular velocity ``R_start r / dt``.
    """

    def __init__(self, T_start: np.ndarray, t0: float, dt: float, D: np.ndarray) -> None:
        self.T_start, self.t0, self.dt = np.array(T_start, dtype=np.float64), float(t0), float(dt)
        self.rotvec = Rotation.from_matrix(D[:3, :3]).as_rotvec()  # (3,) rad, start frame
        self.shift = np.array(D[:3, 3], dtype=np.float64)  # (3,) m, start frame
        self.duration = self.t0 + self.dt

    def poses(self, t: np.ndarray) -> np.ndarray:
        """Poses (N, 4, 4) at times ``t`` (N,) seconds."""
        s = (np.atleast_1d(np.asarray(t, dtype=np.float64)) - self.t0) / self.dt  # (N,)
        R0, p0 = self.T_start[:3, :3], self.T_start[:3, 3]
        out = np.zeros((len(s), 4, 4))
        out[:, :3, :3] = R0 @ Rotation.from_rotvec(s[:, None] * self.rotvec).as_matrix()
        out[:, :3, 3] = p0 + s[:, None] * (R0 @ self.shift)
        out[:, 3, 3] = 1.0
        return out

    def twists(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-frame velocity (N, 3) m/s and angular velocity (N, 3) rad/s: constant over the step."""
        n = len(np.atleast_1d(t))
        R0 = self.T_start[:3, :3]
        v, w = R0 @ self.shift / self.dt, R0 @ self.rotvec / self.dt
        return np.repeat(v[None], n, axis=0), np.repeat(w[None], n, axis=0)


def clip_motion(D: np.ndarray, max_shift_m: float, max_angle_rad: float) -> np.ndarray:
    """``D`` (4, 4) with its translation and rotation angle scaled down to at most the given bounds."""
    shift = D[:3, 3]
    norm = float(np.linalg.norm(shift))
    if norm > max_shift_m:
        shift = shift * (max_shift_m / norm)
    rotvec = Rotation.from_matrix(D[:3, :3]).as_rotvec()
    angle = float(np.linalg.norm(rotvec))
    if angle > max_angle_rad:
        rotvec = rotvec * (max_angle_rad / angle)
    return make_pose(Rotation.from_rotvec(rotvec).as_matrix(), shift)


def scale_motion(D: np.ndarray, s: float) -> np.ndarray:
    """``D`` (4, 4) with its rotation angle and translation scaled by ``s``: a share of the motion."""
    rotvec = Rotation.from_matrix(D[:3, :3]).as_rotvec() * s
    return make_pose(Rotation.from_rotvec(rotvec).as_matrix(), D[:3, 3] * s)


class Pilot:
    """Commands one :class:`StepMotion` per tracking step towards the reference trajectory's next waypoint."""

    def __init__(self, reference: Trajectory, config: PilotConfig) -> None:
        self.reference, self.config = reference, config

    @property
    def closed_loop(self) -> bool:
        """Whether the rig is steered (True) or replays the reference (False)."""
        return self.config.mode == "closed_loop"

    def command(self, t0: float, t1: float, T_true: np.ndarray, T_est: np.ndarray) -> StepMotion:
        """The rig's motion from ``t0`` to ``t1`` s: towards ``reference(t1)`` as seen from ``T_est``."""
        dt = t1 - t0
        tau = self.config.correction_time_s
        if tau == 0:  # deadbeat: the whole estimated offset in this step
            D = invert_pose(T_est) @ self.reference.pose(t1)  # desired motion in the estimated camera frame
        else:
            ref0 = self.reference.pose(t0)
            ahead = invert_pose(ref0) @ self.reference.pose(t1)  # the reference's step
            offset = invert_pose(T_est) @ ref0  # the reference, seen from the estimate
            D = scale_motion(offset, -np.expm1(-dt / tau)) @ ahead
        D = clip_motion(
            D, self.config.max_speed_m_s * dt, np.radians(self.config.max_angular_speed_deg_s) * dt
        )
        return StepMotion(T_true, t0, dt, D)
