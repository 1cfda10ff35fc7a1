"""Smooth 6-DoF trajectories for the camera rig and for moving bodies (docs/design.md §2).

Poses are (4, 4) float64 ``T_wb`` (body -> world, world z up). For the camera rig the body frame is the
OpenCV camera frame (x right, y down, z forward). ``twist(t)`` returns the world-frame velocity of the
body origin and the world-frame angular velocity, analytic from the spline derivatives, because the event
simulator chooses its render rate from them.

Closed paths are periodic cubic splines through the waypoints, knotted by chord length and then slowed
uniformly (knot times scaled by ``s``: velocities scale by ``1/s``, accelerations by ``1/s**2``) until
every sampled speed and acceleration is within its bound; the binding bound is met with equality.
"""

from __future__ import annotations

import abc

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline

from etsim.errors import ConfigError
from etsim.geometry import quat_wxyz_to_matrix

#: Samples per spline segment when measuring peak speeds and accelerations.
SAMPLES_PER_SEGMENT = 50
#: Smallest allowed sine of the angle between the look direction and ``up`` (below: roll is ill-defined).
MIN_SIN_LOOK_UP = 1e-3


class Trajectory(abc.ABC):
    """A rigid-body pose ``T_wb`` (body -> world) as a function of sim time in seconds."""

    #: One loop period for closed paths, the last keyframe time for keyframes, ``inf`` when static.
    duration: float

    @abc.abstractmethod
    def poses(self, t: np.ndarray) -> np.ndarray:
        """Poses (N, 4, 4) at times ``t`` (N,) in seconds."""

    @abc.abstractmethod
    def twists(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-frame body-origin velocity (N, 3) m/s and angular velocity (N, 3) rad/s at times (N,)."""

    def pose(self, t: float) -> np.ndarray:
        """Pose (4, 4) at time ``t`` seconds."""
        return self.poses(np.array([t], dtype=np.float64))[0]

    def twist(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """World-frame ``(v (3,) m/s, w (3,) rad/s)`` at time ``t`` seconds."""
        v, w = self.twists(np.array([t], dtype=np.float64))
        return v[0], w[0]


# ---------------------------------------------------------------------------------------------- helpers


def _stack_poses(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Poses (N, 4, 4) from rotations (N, 3, 3) and translations (N, 3)."""
    T = np.zeros((len(p), 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = p
    T[:, 3, 3] = 1.0
    return T


def _times(t: np.ndarray) -> np.ndarray:
    """Times as a finite float64 vector (N,)."""
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise ConfigError(f"trajectory times must be a finite 1-D array, got shape {t.shape}")
    return t


def _points(name: str, a: object, rows: int | None = None, min_rows: int = 1) -> np.ndarray:
    """Validate a finite (K, 3) array; ``rows`` forces K, ``min_rows`` bounds it below."""
    P = np.asarray(a, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ConfigError(f"{name} must have shape (K, 3), got {P.shape}")
    if rows is not None and len(P) != rows:
        raise ConfigError(f"{name} must have {rows} rows (one per waypoint), got {len(P)}")
    if len(P) < min_rows:
        raise ConfigError(f"{name} needs at least {min_rows} waypoints for a closed spline, got {len(P)}")
    if not np.all(np.isfinite(P)):
        raise ConfigError(f"{name} contains non-finite values")
    return P


def _unit(name: str, a: object) -> np.ndarray:
    """Validate a finite nonzero 3-vector and normalise it."""
    v = np.asarray(a, dtype=np.float64).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-12:
        raise ConfigError(f"{name} must be a finite nonzero 3-vector, got {a!r}")
    return v / np.linalg.norm(v)


def _positive(name: str, value: float | None) -> float:
    """Validate a finite positive bound."""
    if value is None or not np.isfinite(value) or value <= 0:
        raise ConfigError(f"{name} must be a finite positive number, got {value!r}")
    return float(value)


def _quat(name: str, q: object) -> np.ndarray:
    """Validate a finite, normalisable (w, x, y, z) quaternion and return its unit version (4,)."""
    q = np.asarray(q, dtype=np.float64).reshape(-1)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-8:
        raise ConfigError(f"{name} must be a finite nonzero (w, x, y, z) quaternion, got {q!r}")
    return q / np.linalg.norm(q)


def _chord_knots(name: str, P: np.ndarray) -> np.ndarray:
    """Cumulative chord lengths (K+1,) of the closed polygon P[0] .. P[K-1] -> P[0]."""
    chords = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)  # (K,) metres
    bad = np.flatnonzero(chords < 1e-9)
    if bad.size:
        i = int(bad[0])
        raise ConfigError(f"{name}[{i}] and {name}[{(i + 1) % len(P)}] coincide (closed path needs a gap)")
    return np.concatenate([[0.0], np.cumsum(chords)])


def _periodic_spline(knots: np.ndarray, values: np.ndarray) -> CubicSpline:
    """C2 periodic cubic spline through ``values`` (K, ...) at knots (K+1,), closed back to values[0]."""
    return CubicSpline(knots, np.concatenate([values, values[:1]]), axis=0, bc_type="periodic")


def _dense_grid(knots: np.ndarray) -> np.ndarray:
    """``SAMPLES_PER_SEGMENT`` samples per segment, knots included, last knot excluded (periodic)."""
    frac = np.arange(SAMPLES_PER_SEGMENT) / SAMPLES_PER_SEGMENT
    return (knots[:-1, None] + np.diff(knots)[:, None] * frac).reshape(-1)


def _time_scale(peaks: dict[str, float], bounds: dict[str, float], orders: dict[str, int]) -> float:
    """Smallest uniform slow-down ``s`` so that ``peak / s**order <= bound`` for every quantity."""
    return max((peaks[k] / bounds[k]) ** (1.0 / orders[k]) for k in bounds)


def _rot_z(angle: np.ndarray) -> np.ndarray:
    """Rotations (N, 3, 3) about z by ``angle`` (N,) radians."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros((len(angle), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def _look_at_frame(f: np.ndarray, df: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV camera rotation (N, 3, 3) looking along f (N, 3), image-up near ``up``, and its ω (N, 3).

    ``z = f/|f|``, ``x = (f × up)/|f × up|``, ``y = z × x``; ω = ½ Σ e_i × ė_i from the time derivative
    ``df`` of the look vector.
    """
    nf = np.linalg.norm(f, axis=1, keepdims=True)
    z = f / nf
    dz = (df - z * np.sum(z * df, axis=1, keepdims=True)) / nf
    a, da = np.cross(f, up), np.cross(df, up)
    na = np.linalg.norm(a, axis=1, keepdims=True)
    x = a / na
    dx = (da - x * np.sum(x * da, axis=1, keepdims=True)) / na
    y = np.cross(z, x)
    dy = np.cross(dz, x) + np.cross(z, dx)
    w = 0.5 * (np.cross(x, dx) + np.cross(y, dy) + np.cross(z, dz))
    return np.stack([x, y, z], axis=-1), w


def _peak_norm(a: np.ndarray) -> float:
    """Largest row norm of (N, 3)."""
    return float(np.max(np.linalg.norm(a, axis=1)))


# ------------------------------------------------------------------------------------------ trajectories


class LookAtTrajectory(Trajectory):
    """Closed camera loop through waypoints that keeps looking at a moving target, within rate bounds.

    Attributes:
        knot_times: (K+1,) seconds at which the loop passes waypoint ``i`` (the last one is ``duration``,
            back at waypoint 0).
        duration: one loop period, seconds; ``pose(t)`` wraps ``t`` modulo it.
        peak_rates: sampled maxima after time scaling: ``speed`` m/s, ``accel`` m/s², ``angular_speed``
            rad/s, ``angular_accel`` rad/s².
    """

    def __init__(
        self,
        positions: np.ndarray,  # (K, 3) m, world
        targets: np.ndarray,  # (K, 3) m, world
        roll: np.ndarray,  # (K,) rad about the camera z axis
        *,
        max_speed: float,
        max_accel: float,
        max_angular_speed: float,
        max_angular_accel: float,
        up: tuple[float, float, float] = (0.0, 0.0, 1.0),
    ) -> None:
        P = _points("positions", positions, min_rows=3)
        Q = _points("targets", targets, rows=len(P))
        r = np.asarray(roll, dtype=np.float64).reshape(-1)
        if r.shape != (len(P),) or not np.all(np.isfinite(r)):
            raise ConfigError(f"roll must be {len(P)} finite angles in radians, got shape {r.shape}")
        self.up = _unit("up", up)
        bounds = {
            "speed": _positive("max_speed", max_speed),
            "accel": _positive("max_accel", max_accel),
            "angular_speed": _positive("max_angular_speed", max_angular_speed),
            "angular_accel": _positive("max_angular_accel", max_angular_accel),
        }
        u = _chord_knots("positions", P)
        self._fit(u, P, Q, r)
        self._check_look(_dense_grid(u))
        orders = {"speed": 1, "accel": 2, "angular_speed": 1, "angular_accel": 2}
        s = _time_scale(self._peaks(u), bounds, orders)
        self.knot_times = s * u
        self.duration = float(self.knot_times[-1])
        self._fit(self.knot_times, P, Q, r)
        self.peak_rates = self._peaks(self.knot_times)

    def _fit(self, knots: np.ndarray, P: np.ndarray, Q: np.ndarray, roll: np.ndarray) -> None:
        """Periodic splines of position, target and roll over ``knots`` (K+1,)."""
        self._pos = _periodic_spline(knots, P)
        self._tgt = _periodic_spline(knots, Q)
        self._roll = _periodic_spline(knots, roll)

    def _check_look(self, tau: np.ndarray) -> None:
        """Raise if the target meets the camera or the look direction turns parallel to ``up``."""
        f = self._tgt(tau) - self._pos(tau)  # (N, 3)
        nf = np.linalg.norm(f, axis=1)
        seg = np.searchsorted(self._pos.x, tau, side="right") - 1
        if np.any(nf < 1e-9):
            i = int(seg[np.argmax(nf < 1e-9)])
            raise ConfigError(f"target coincides with camera position between waypoints {i} and {i + 1}")
        sin_up = np.linalg.norm(np.cross(f / nf[:, None], self.up), axis=1)
        if np.any(sin_up < MIN_SIN_LOOK_UP):
            i = int(seg[np.argmax(sin_up < MIN_SIN_LOOK_UP)])
            raise ConfigError(
                f"look direction is parallel to up={self.up.tolist()} between waypoints {i} and {i + 1}; "
                "move the target or the waypoint so the camera does not look straight up or down"
            )

    def _eval(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position (N, 3), rotation (N, 3, 3), velocity (N, 3), angular velocity (N, 3) at spline time."""
        p, v = self._pos(tau), self._pos(tau, 1)
        f, df = self._tgt(tau) - p, self._tgt(tau, 1) - v
        R0, w0 = _look_at_frame(f, df, self.up)
        R = R0 @ _rot_z(self._roll(tau))
        w = w0 + self._roll(tau, 1)[:, None] * R0[:, :, 2]  # roll spins about the camera z axis
        return p, R, v, w

    def _peaks(self, knots: np.ndarray) -> dict[str, float]:
        """Sampled maxima of speed, accel, angular speed and angular accel over one loop of ``knots``."""
        tau = _dense_grid(knots)
        h = 1e-4 * float(np.min(np.diff(knots)))  # central-difference step for angular accel
        _, _, v, w = self._eval(tau)
        dw = (self._eval(tau + h)[3] - self._eval(tau - h)[3]) / (2 * h)
        return {
            "speed": _peak_norm(v),
            "accel": _peak_norm(self._pos(tau, 2)),
            "angular_speed": _peak_norm(w),
            "angular_accel": _peak_norm(dw),
        }

    def poses(self, t: np.ndarray) -> np.ndarray:
        """Poses (N, 4, 4) at times ``t`` (N,) seconds, wrapping periodically."""
        p, R, _, _ = self._eval(np.mod(_times(t), self.duration))
        return _stack_poses(R, p)

    def twists(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-frame velocity (N, 3) m/s and angular velocity (N, 3) rad/s at times (N,)."""
        _, _, v, w = self._eval(np.mod(_times(t), self.duration))
        return v, w


class KeyframeTrajectory(Trajectory):
    """Timed keyframes joined by a clamped cubic position spline and a rotation spline; holds outside.

    Attributes:
        knot_times: (K,) keyframe times, seconds.
        duration: the last keyframe time; after it (and before the first) the pose holds, twist zero.
    """

    def __init__(self, times: np.ndarray, positions: np.ndarray, quats_wxyz: np.ndarray) -> None:
        t = np.asarray(times, dtype=np.float64)
        if t.ndim != 1 or len(t) < 2:
            raise ConfigError(f"keyframe times must be a 1-D array of at least 2 times, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ConfigError("keyframe times contain non-finite values")
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ConfigError(f"keyframe times must increase strictly: times[{i}]={t[i]} <= times[{i - 1}]")
        P = _points("keyframe positions", positions, rows=len(t))
        q = np.asarray(quats_wxyz, dtype=np.float64)
        if q.shape != (len(t), 4):
            raise ConfigError(f"keyframe quats_wxyz must have shape ({len(t)}, 4), got {q.shape}")
        q = np.stack([_quat(f"quats_wxyz[{i}]", qi) for i, qi in enumerate(q)])
        self.knot_times = t
        self.duration = float(t[-1])
        self._pos = CubicSpline(t, P, axis=0, bc_type="clamped")  # zero velocity at both ends
        self._rot = RotationSpline(t, Rotation.from_quat(q[:, [1, 2, 3, 0]]))

    def poses(self, t: np.ndarray) -> np.ndarray:
        """Poses (N, 4, 4) at times (N,), clamped to the keyframe range."""
        tc = np.clip(_times(t), self.knot_times[0], self.knot_times[-1])
        return _stack_poses(self._rot(tc).as_matrix(), self._pos(tc))

    def twists(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-frame velocity (N, 3) and angular velocity (N, 3); zero outside the keyframe range."""
        t = _times(t)
        inside = ((t >= self.knot_times[0]) & (t <= self.knot_times[-1]))[:, None]
        tc = np.clip(t, self.knot_times[0], self.knot_times[-1])
        w_body = self._rot(tc, 1)  # scipy's rate is in the body frame
        w = np.einsum("nij,nj->ni", self._rot(tc).as_matrix(), w_body)
        return np.where(inside, self._pos(tc, 1), 0.0), np.where(inside, w, 0.0)


class SpinPathTrajectory(Trajectory):
    """A moving object: closed position loop (or a fixed point) with a constant spin in its body frame.

    Orientation is ``R0 @ Rot(axis, spin_rate * t)``; with one waypoint the object only spins.

    Attributes:
        knot_times: (K+1,) seconds at which the loop passes waypoint ``i``; ``[0.0]`` for one waypoint.
        duration: loop period of the position, seconds (``inf`` for one waypoint).
        peak_rates: sampled maxima ``speed`` m/s and ``accel`` m/s² after time scaling (empty if static).
    """

    def __init__(
        self,
        positions: np.ndarray,  # (K, 3) m, world; K == 1 or K >= 3
        *,
        axis: tuple[float, float, float] = (0.0, 0.0, 1.0),  # body frame
        spin_rate: float = 0.0,  # rad/s, right-handed about axis
        initial_quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
        max_speed: float | None = None,  # m/s, required when K >= 3
        max_accel: float | None = None,  # m/s², required when K >= 3
    ) -> None:
        P = _points("positions", positions)
        if len(P) == 2:
            raise ConfigError("positions needs 1 waypoint (spin in place) or at least 3 (closed loop), got 2")
        if not np.isfinite(spin_rate):
            raise ConfigError(f"spin_rate must be finite, got {spin_rate!r}")
        self.axis = _unit("axis", axis)
        self.spin_rate = float(spin_rate)
        self.R0 = quat_wxyz_to_matrix(_quat("initial_quat_wxyz", initial_quat_wxyz))
        self.peak_rates: dict[str, float] = {}
        if len(P) == 1:
            self._p0, self._pos = P[0], None
            self.knot_times, self.duration = np.zeros(1), float("inf")
            return
        bounds = {"speed": _positive("max_speed", max_speed), "accel": _positive("max_accel", max_accel)}
        u = _chord_knots("positions", P)
        s = _time_scale(self._peaks(_periodic_spline(u, P), u), bounds, {"speed": 1, "accel": 2})
        self.knot_times = s * u
        self.duration = float(self.knot_times[-1])
        self._pos = _periodic_spline(self.knot_times, P)
        self.peak_rates = self._peaks(self._pos, self.knot_times)

    @staticmethod
    def _peaks(spline: CubicSpline, knots: np.ndarray) -> dict[str, float]:
        """Sampled maxima of speed and accel of a position spline over one loop."""
        tau = _dense_grid(knots)
        return {"speed": _peak_norm(spline(tau, 1)), "accel": _peak_norm(spline(tau, 2))}

    def poses(self, t: np.ndarray) -> np.ndarray:
        """Poses (N, 4, 4) at times (N,); the position loop wraps, the spin keeps turning."""
        t = _times(t)
        spin = Rotation.from_rotvec(np.outer(self.spin_rate * t, self.axis)).as_matrix()  # (N, 3, 3)
        p = (
            np.broadcast_to(self._p0, (len(t), 3))
            if self._pos is None
            else self._pos(np.mod(t, self.duration))
        )
        return _stack_poses(self.R0 @ spin, p)

    def twists(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-frame velocity (N, 3) and angular velocity (N, 3) (constant: ``R0 @ axis * spin_rate``)."""
        t = _times(t)
        v = np.zeros((len(t), 3)) if self._pos is None else self._pos(np.mod(t, self.duration), 1)
        w = np.broadcast_to(self.R0 @ self.axis * self.spin_rate, (len(t), 3)).copy()
        return v, w


class StaticTrajectory(Trajectory):
    """A fixed pose forever (``duration = inf``, twist zero)."""

    def __init__(self, T: np.ndarray) -> None:
        T = np.asarray(T, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ConfigError(f"static pose must be a finite (4, 4) matrix, got shape {T.shape}")
        R = T[:3, :3]
        rigid = np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0
        if not rigid or not np.allclose(T[3], [0, 0, 0, 1]):
            raise ConfigError("static pose must be rigid: orthonormal rotation and last row (0, 0, 0, 1)")
        self.T = T.copy()
        self.duration = float("inf")

    def poses(self, t: np.ndarray) -> np.ndarray:
        """The fixed pose repeated (N, 4, 4)."""
        return np.repeat(self.T[None], len(_times(t)), axis=0)

    def twists(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Zero velocity and angular velocity (N, 3) each."""
        n = len(_times(t))
        return np.zeros((n, 3)), np.zeros((n, 3))
