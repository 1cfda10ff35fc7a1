"""Trajectories against independent truth: finite differences of poses, hand-built rotations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from etsim.scene.trajectory import (
    KeyframeTrajectory,
    LookAtTrajectory,
    SpinPathTrajectory,
    StaticTrajectory,
)

# A tilted loop around the origin, looking at a target that wanders near the origin.
POSITIONS = np.array(
    [[2.0, 0.0, 1.0], [0.5, 1.8, 1.4], [-1.8, 0.4, 0.8], [-0.6, -1.9, 1.2], [1.2, -1.3, 0.9]]
)
TARGETS = np.array([[0.0, 0.0, 0.3], [0.2, 0.1, 0.2], [0.0, -0.2, 0.4], [-0.1, 0.0, 0.3], [0.1, 0.1, 0.2]])
ROLL = np.array([0.0, 0.2, -0.1, 0.3, 0.05])
BOUNDS = {"max_speed": 1.0, "max_accel": 2.0, "max_angular_speed": 1.5, "max_angular_accel": 4.0}


def look_at(roll=ROLL, **bounds) -> LookAtTrajectory:
    return LookAtTrajectory(POSITIONS, TARGETS, roll, **{**BOUNDS, **bounds})


def fd_rates(traj, t0: float, t1: float, n: int = 20001):
    """Speeds, accels, angular speeds, angular accels (world) by finite differences of ``poses``."""
    t = np.linspace(t0, t1, n)
    dt = t[1] - t[0]
    T = traj.poses(t)
    p, R = T[:, :3, 3], T[:, :3, :3]
    v = np.diff(p, axis=0) / dt
    a = np.diff(p, n=2, axis=0) / dt**2
    w = Rotation.from_matrix(R[1:] @ np.swapaxes(R[:-1], 1, 2)).as_rotvec() / dt  # world frame
    alpha = np.diff(w, axis=0) / dt
    return [np.linalg.norm(x, axis=1) for x in (v, a, w, alpha)], v, w


def fd_twist(traj, t: float, h: float = 1e-6):
    """World-frame (v, w) at t by central differences of two poses."""
    Tm, Tp = traj.poses(np.array([t - h, t + h]))
    v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
    w = Rotation.from_matrix(Tp[:3, :3] @ Tm[:3, :3].T).as_rotvec() / (2 * h)
    return v, w


def test_look_at_rates_respect_bounds_and_one_is_tight():
    traj = look_at()
    peaks, _, _ = fd_rates(traj, 0.0, traj.duration)
    ratios = [float(np.max(x)) / b for x, b in zip(peaks, BOUNDS.values(), strict=True)]
    assert max(ratios) <= 1.02, ratios
    assert max(ratios) >= 0.90, ratios


@pytest.mark.parametrize("binding", list(BOUNDS))
def test_each_bound_can_be_the_binding_one(binding):
    bounds = {k: 1e6 for k in BOUNDS} | {binding: BOUNDS[binding]}
    traj = look_at(**bounds)
    peaks, _, _ = fd_rates(traj, 0.0, traj.duration)
    i = list(BOUNDS).index(binding)
    ratio = float(np.max(peaks[i])) / BOUNDS[binding]
    assert 0.90 <= ratio <= 1.02, ratio
    assert traj.peak_rates[binding.removeprefix("max_")] == pytest.approx(BOUNDS[binding], rel=1e-6)


def test_look_at_is_periodic_and_smooth_across_the_seam():
    traj = look_at()
    D = traj.duration
    np.testing.assert_allclose(traj.pose(0.0), traj.pose(D), atol=1e-12)
    np.testing.assert_allclose(traj.pose(0.3), traj.pose(0.3 + 3 * D), atol=1e-9)
    for a, b in zip(traj.twist(D - 1e-9), traj.twist(1e-9), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
    # Finite-difference velocity straight across the seam has no jump.
    _, v, w = fd_rates(traj, D - 1e-3, D + 1e-3, n=201)
    assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) < 1e-3
    assert np.max(np.linalg.norm(np.diff(w, axis=0), axis=1)) < 1e-3


def test_look_at_passes_waypoints_and_looks_at_targets():
    traj = look_at(roll=np.zeros(5))
    assert traj.knot_times.shape == (6,)
    assert traj.knot_times[0] == 0.0 and traj.knot_times[-1] == pytest.approx(traj.duration)
    for i, t in enumerate(traj.knot_times[:-1]):
        T = traj.pose(t)
        np.testing.assert_allclose(T[:3, 3], POSITIONS[i], atol=1e-12)
        look = TARGETS[i] - POSITIONS[i]
        np.testing.assert_allclose(T[:3, 2], look / np.linalg.norm(look), atol=1e-12)
        assert T[:3, 1] @ np.array([0.0, 0.0, -1.0]) > 0  # image up (-y) has positive dot with world up
        assert abs(T[:3, 0] @ np.array([0.0, 0.0, 1.0])) < 1e-12  # no roll: image x stays horizontal
        np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_roll_rotates_about_the_optical_axis():
    c = 0.4
    flat, rolled = look_at(roll=np.zeros(5)), look_at(roll=np.full(5, c))
    np.testing.assert_allclose(rolled.knot_times, flat.knot_times)  # constant roll adds no rates
    Rz = np.array([[np.cos(c), -np.sin(c), 0.0], [np.sin(c), np.cos(c), 0.0], [0.0, 0.0, 1.0]])
    t = np.linspace(0.0, flat.duration, 13)
    np.testing.assert_allclose(rolled.poses(t)[:, :3, :3], flat.poses(t)[:, :3, :3] @ Rz, atol=1e-12)


@pytest.mark.parametrize("which", ["look_at", "keyframe", "spin_path", "spin_only"])
def test_twist_matches_finite_differences(which):
    traj = {
        "look_at": look_at,
        "keyframe": lambda: keyframes()[0],
        "spin_path": lambda: SpinPathTrajectory(
            POSITIONS,
            axis=(1, 1, 0),
            spin_rate=2.0,
            initial_quat_wxyz=(0.9, 0.1, 0.3, 0.2),
            max_speed=0.5,
            max_accel=1.0,
        ),
        "spin_only": lambda: SpinPathTrajectory(POSITIONS[:1], axis=(0, 1, 2), spin_rate=-1.3),
    }[which]()
    end = traj.duration if np.isfinite(traj.duration) else 5.0
    for t in np.linspace(0.01, end - 0.01, 17):
        v, w = traj.twist(t)
        v_fd, w_fd = fd_twist(traj, t)
        np.testing.assert_allclose(v, v_fd, atol=1e-4 * max(1.0, np.linalg.norm(v_fd)))
        np.testing.assert_allclose(w, w_fd, atol=1e-4 * max(1.0, np.linalg.norm(w_fd)))


def keyframes():
    times = np.array([0.5, 1.0, 2.0, 2.5])
    P = np.array([[0.0, 0.0, 1.0], [1.0, 0.5, 1.0], [1.5, -0.5, 1.2], [0.0, 0.0, 1.5]])
    q = Rotation.from_euler("zyx", [[0, 0, 0], [0.5, 0.1, 0], [1.0, -0.2, 0.3], [1.5, 0, 0.1]]).as_quat()
    q_wxyz = q[:, [3, 0, 1, 2]] * np.array([[1.0], [-2.0], [1.0], [0.5]])  # sign and scale must not matter
    return KeyframeTrajectory(times, P, q_wxyz), times, P, q


def test_keyframes_interpolate_exactly_and_hold_outside():
    traj, times, P, q = keyframes()
    np.testing.assert_array_equal(traj.knot_times, times)
    assert traj.duration == 2.5
    for i, t in enumerate(times):
        T = traj.pose(t)
        np.testing.assert_allclose(T[:3, 3], P[i], atol=1e-12)
        np.testing.assert_allclose(T[:3, :3], Rotation.from_quat(q[i]).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(traj.pose(-3.0), traj.pose(0.5))
    np.testing.assert_allclose(traj.pose(10.0), traj.pose(2.5))
    for t in (0.0, 3.0, 100.0):
        v, w = traj.twist(t)
        assert not v.any() and not w.any()


def test_spin_path_spins_at_rate_about_body_axis():
    axis = np.array([0.0, 0.6, 0.8])
    q0 = np.array([0.8, 0.2, -0.4, 0.4]) / np.linalg.norm([0.8, 0.2, -0.4, 0.4])
    traj = SpinPathTrajectory(
        POSITIONS, axis=axis, spin_rate=0.7, initial_quat_wxyz=q0, max_speed=0.5, max_accel=1.0
    )
    R0 = Rotation.from_quat(q0[[1, 2, 3, 0]]).as_matrix()
    for t in (0.0, 0.5, 2.0, 4.0):
        R = traj.pose(t)[:3, :3]
        np.testing.assert_allclose(Rotation.from_matrix(R0.T @ R).as_rotvec(), axis * 0.7 * t, atol=1e-12)
    peaks, _, _ = fd_rates(traj, 0.0, traj.duration)
    ratios = [float(np.max(peaks[0])) / 0.5, float(np.max(peaks[1])) / 1.0]
    assert max(ratios) <= 1.02 and max(ratios) >= 0.90, ratios
    for i, t in enumerate(traj.knot_times[:-1]):
        np.testing.assert_allclose(traj.pose(t)[:3, 3], POSITIONS[i], atol=1e-12)
    np.testing.assert_allclose(traj.pose(traj.duration)[:3, 3], POSITIONS[0], atol=1e-12)


def test_spin_in_place_and_static():
    spin = SpinPathTrajectory([[1.0, 2.0, 3.0]], spin_rate=1.0)
    assert spin.duration == np.inf
    np.testing.assert_allclose(spin.poses(np.array([0.0, 7.0]))[:, :3, 3], [[1, 2, 3], [1, 2, 3]])
    T = np.eye(4)
    T[:3, 3] = [1.0, 0.0, 2.0]
    static = StaticTrajectory(T)
    assert static.duration == np.inf
    np.testing.assert_array_equal(static.poses(np.array([0.0, 1.0, 9.0])), np.stack([T] * 3))
    v, w = static.twist(3.0)
    assert not v.any() and not w.any()


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: LookAtTrajectory(POSITIONS[:2], TARGETS[:2], ROLL[:2], **BOUNDS), "at least 3"),
        (lambda: LookAtTrajectory(POSITIONS[[0, 0, 1]], TARGETS[:3], ROLL[:3], **BOUNDS), r"positions\[0\]"),
        (lambda: LookAtTrajectory(POSITIONS, TARGETS[:4], ROLL, **BOUNDS), "targets must have 5 rows"),
        (
            lambda: LookAtTrajectory(POSITIONS, POSITIONS + np.array([0.0, 0.0, 1.0]), ROLL, **BOUNDS),
            "parallel to up",
        ),
        (lambda: LookAtTrajectory(POSITIONS, POSITIONS, ROLL, **BOUNDS), "coincides"),
        (lambda: LookAtTrajectory(POSITIONS, TARGETS, ROLL[:3], **BOUNDS), "roll"),
        (lambda: look_at(max_speed=0.0), "max_speed"),
        (lambda: look_at(up=(0, 0, 0)), "up"),
        (
            lambda: KeyframeTrajectory([0, 1, 1], np.zeros((3, 3)), np.tile([1, 0, 0, 0], (3, 1))),
            r"times\[2\]",
        ),
        (lambda: KeyframeTrajectory([0], np.zeros((1, 3)), [[1, 0, 0, 0]]), "at least 2"),
        (
            lambda: KeyframeTrajectory([0, 1], np.zeros((2, 3)), [[1, 0, 0, 0], [0, 0, 0, 0]]),
            r"quats_wxyz\[1\]",
        ),
        (lambda: KeyframeTrajectory([0, 1], [[0, 0, np.nan], [0, 0, 0]], np.eye(4)[:2]), "non-finite"),
        (lambda: SpinPathTrajectory(POSITIONS[:2], max_speed=1, max_accel=1), "got 2"),
        (lambda: SpinPathTrajectory(POSITIONS, max_accel=1.0), "max_speed"),
        (lambda: SpinPathTrajectory(POSITIONS[:1], axis=(0, 0, 0)), "axis"),
        (lambda: StaticTrajectory(np.diag([1.0, 1.0, -1.0, 1.0])), "rigid"),
    ],
)
def test_bad_inputs_raise_naming_the_problem(make, match):
    with pytest.raises(ValueError, match=match):
        make()
