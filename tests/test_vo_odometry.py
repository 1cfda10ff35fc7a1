"""Rigid alignment, RANSAC and feature odometry against synthetic scenes with a known camera path."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from etsim.config import validate
from etsim.errors import ConfigError, EtsimError
from etsim.geometry import invert_pose, make_pose, pose_root, transform_points
from etsim.vo.alignment import is_degenerate, ransac_rigid, umeyama
from etsim.vo.metrics import end_point_drift_pct, path_length
from etsim.vo.odometry import FeatureOdometry, OdometryConfig

RATE_HZ = 240.0


def _random_transform(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return Rotation.random(random_state=rng).as_matrix(), rng.normal(0, 2, 3)


@pytest.mark.parametrize("with_scale", [False, True])
def test_umeyama_recovers_random_transform(with_scale):
    rng = np.random.default_rng(0)
    R, t = _random_transform(rng)
    s = 1.7 if with_scale else 1.0
    P = rng.normal(0, 1, (30, 3))
    R_hat, t_hat, s_hat = umeyama(P, s * P @ R.T + t, with_scale=with_scale)
    np.testing.assert_allclose(R_hat, R, atol=1e-12)
    np.testing.assert_allclose(t_hat, t, atol=1e-12)
    assert s_hat == pytest.approx(s, abs=1e-12)


def test_umeyama_returns_proper_rotation_for_reflected_points():
    rng = np.random.default_rng(1)
    P = rng.normal(0, 1, (20, 3))
    R_hat, _, _ = umeyama(P, P * np.array([1.0, 1.0, -1.0]))  # a mirror image: the best rotation, not it
    assert np.linalg.det(R_hat) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(R_hat @ R_hat.T, np.eye(3), atol=1e-12)


def test_umeyama_collinear_still_fits_and_is_flagged_degenerate():
    rng = np.random.default_rng(2)
    R, t = _random_transform(rng)
    P = np.outer(np.linspace(-1, 1, 10), [0.3, -0.5, 0.8])
    R_hat, t_hat, _ = umeyama(P, P @ R.T + t)
    np.testing.assert_allclose(P @ R_hat.T + t_hat, P @ R.T + t, atol=1e-12)
    assert is_degenerate(P) and is_degenerate(P[:2]) and not is_degenerate(rng.normal(0, 1, (3, 3)))


def _outlier_problem(seed: int, n: int = 100, outlier_frac: float = 0.4):
    rng = np.random.default_rng(seed)
    R, t = _random_transform(rng)
    P = rng.uniform(-3, 3, (n, 3))
    Q = P @ R.T + t
    bad = rng.permutation(n)[: int(outlier_frac * n)]
    Q[bad] += rng.uniform(0.1, 1.0, (bad.size, 1)) * rng.normal(0, 1, (bad.size, 3))
    truth = np.ones(n, dtype=bool)
    truth[bad] = False
    return P, Q, R, t, truth


def test_ransac_recovers_transform_with_40pct_outliers():
    P, Q, R, t, truth = _outlier_problem(3)
    fit = ransac_rigid(P, Q, np.random.default_rng(0), threshold_m=0.01, iterations=100, min_inliers=8)
    assert fit.ok
    assert np.array_equal(fit.inliers, truth) and fit.n_inliers == 60
    np.testing.assert_allclose(fit.R, R, atol=1e-12)
    np.testing.assert_allclose(fit.t, t, atol=1e-12)


def test_ransac_same_seed_same_result():
    P, Q, *_ = _outlier_problem(4, outlier_frac=0.6)
    a, b = (ransac_rigid(P, Q, np.random.default_rng(7), 0.01, 20, 8) for _ in range(2))
    assert np.array_equal(a.R, b.R) and np.array_equal(a.t, b.t) and np.array_equal(a.inliers, b.inliers)


def test_ransac_degenerate_input_is_not_ok():
    rng = np.random.default_rng(5)
    line = np.outer(np.linspace(0, 1, 20), [1.0, 2.0, 3.0])
    cases = [
        (line, line + 1.0),  # collinear
        (np.zeros((2, 3)), np.zeros((2, 3))),  # two points
        (np.zeros((0, 3)), np.zeros((0, 3))),  # none
        (rng.normal(0, 1, (20, 3)), rng.normal(0, 1, (20, 3))),  # no consistent motion
    ]
    for P, Q in cases:
        fit = ransac_rigid(P, Q, rng, threshold_m=0.01, iterations=50, min_inliers=8)
        assert not fit.ok and fit.n_inliers == 0 and fit.inliers.shape == (len(P),)
        assert np.array_equal(fit.R, np.eye(3)) and np.array_equal(fit.t, np.zeros(3))


def test_ransac_bad_arguments_raise():
    P = np.zeros((5, 3))
    with pytest.raises(EtsimError, match="matched"):
        ransac_rigid(P, P[:4], np.random.default_rng(0), 0.01, 10, 3)
    with pytest.raises(EtsimError, match="min_inliers >= 3"):
        ransac_rigid(P, P, np.random.default_rng(0), 0.01, 10, 2)
    with pytest.raises(EtsimError, match="ransac_rigid: P: NaN or inf in points 1"):
        ransac_rigid(np.array([[0, 0, 0], [np.nan, 0, 0]]), P[:2], np.random.default_rng(0), 0.01, 10, 3)


# --- odometry on a synthetic room --------------------------------------------------------------------


def _room_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """Points (n, 3) on the walls, floor and ceiling of a 6 x 6 x 3 m room."""
    P = rng.uniform([-3, -3, 0], [3, 3, 3], (n, 3))
    face = rng.integers(0, 6, n)
    axis, side = face % 3, face // 3
    P[np.arange(n), axis] = np.where(
        side == 1, np.array([3.0, 3.0, 3.0])[axis], np.array([-3.0, -3.0, 0.0])[axis]
    )
    return P


def _camera_path(n: int) -> np.ndarray:
    """A smooth (n, 4, 4) T_wc path near the room centre: about 1 m/s, turning as it goes."""
    s = np.arange(n) / RATE_HZ
    positions = np.stack(
        [0.8 * np.sin(1.3 * s), 0.6 * np.sin(0.9 * s + 1.0), 1.5 + 0.2 * np.sin(2.1 * s)], axis=1
    )
    rotvecs = np.stack([0.3 * np.sin(0.7 * s), 0.8 * s, 0.2 * np.cos(1.1 * s)], axis=1)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(rotvecs).as_matrix()
    T[:, :3, 3] = positions
    return T


def _observe(rng, X_world, T_wc, noise_m=0.0, n_slots=160, mover=None):
    """One step's action: up to ``n_slots`` points in a DAVIS346 view (fovy 60°), ids shuffled, spares NaN.

    A ``mover`` ``(ids, world points)`` is a body's points, appended as extra valid slots wherever they are.
    """
    xyz = transform_points(invert_pose(T_wc), X_world)
    z = np.maximum(xyz[:, 2], 1e-9)
    in_view = (xyz[:, 2] > 0.3) & (np.abs(xyz[:, 0] / z) < 173 / 225) & (np.abs(xyz[:, 1] / z) < 130 / 225)
    ids = rng.permutation(np.flatnonzero(in_view))[:n_slots]
    out_xyz = np.full((n_slots, 3), np.nan)
    out_ids = np.full(n_slots, -1)
    valid = np.zeros(n_slots, dtype=bool)
    out_xyz[: ids.size] = xyz[ids] + rng.normal(0, noise_m, (ids.size, 3))
    out_ids[: ids.size], valid[: ids.size] = ids, True
    if mover is not None:
        m_ids, m_world = mover
        out_ids = np.concatenate([out_ids, m_ids])
        out_xyz = np.concatenate([out_xyz, transform_points(invert_pose(T_wc), m_world)])
        valid = np.concatenate([valid, np.ones(m_ids.size, dtype=bool)])
    return out_ids, out_xyz, valid


def _run(seed, n_steps, noise_m=0.0, mover_speed=None, config=None):
    rng = np.random.default_rng(seed)
    X = _room_points(rng, 3000)
    gt = _camera_path(n_steps)
    vo = FeatureOdometry(gt[0], config, seed=seed)
    blob = rng.normal(0, 0.1, (30, 3)) + [2.0, 0.0, 1.5]
    est, steps = [], []
    for k in range(n_steps):
        mover = None
        if mover_speed is not None:
            mover = (10_000 + np.arange(30), blob + [0.0, mover_speed * k / RATE_HZ, 0.0])
        step = vo.update(*_observe(rng, X, gt[k], noise_m, mover=mover))
        est.append(step.T_wc)
        steps.append(step)
    return gt, np.array(est), steps


@pytest.mark.parametrize("keyframe_steps", [1, 48])
def test_odometry_recovers_path_without_noise(keyframe_steps):
    gt, est, steps = _run(0, 240, config=OdometryConfig(keyframe_steps=keyframe_steps))
    assert all(s.ok for s in steps) and min(s.n_common for s in steps[1:]) >= 20
    np.testing.assert_allclose(est, gt, rtol=0, atol=1e-9)
    assert end_point_drift_pct(gt, est) < 1e-6


def test_odometry_with_noise_and_a_fast_moving_body_drifts_below_0p1_pct():
    gt, est, steps = _run(2, 480, noise_m=2e-4, mover_speed=8.0)  # 0.2 mm noise; 8 m/s: 3.3 cm per step
    assert all(s.ok for s in steps)
    rejected = [s.n_inliers <= s.n_common - 30 for s in steps[1:]]  # all 30 points of the body are out
    assert np.mean(rejected) > 0.9
    assert path_length(gt) > 1.5
    assert end_point_drift_pct(gt, est) < 0.1


def test_keyframes_reject_a_slow_body_that_frame_to_frame_keeps():
    # At 1 m/s the body moves 4 mm per step, inside the 2 cm threshold: frame-to-frame fits keep it
    # and its bias adds up; against a 48-step-old keyframe it has moved 20 cm and is rejected.
    drift = {}
    for keyframe_steps in (1, 48):
        gt, est, _ = _run(
            3, 480, noise_m=2e-4, mover_speed=1.0, config=OdometryConfig(keyframe_steps=keyframe_steps)
        )
        drift[keyframe_steps] = end_point_drift_pct(gt, est)
    assert drift[1] > 20.0 and drift[48] < 1.0


def test_odometry_same_seed_same_output():
    _, a, _ = _run(2, 60, noise_m=1e-3)
    _, b, _ = _run(2, 60, noise_m=1e-3)
    assert np.array_equal(a, b)


def test_too_few_features_keeps_constant_velocity():
    rng = np.random.default_rng(3)
    X = _room_points(rng, 3000)
    gt = _camera_path(5)
    vo = FeatureOdometry(gt[0], OdometryConfig(), seed=0)
    vo.update(*_observe(rng, X, gt[0]))
    first = vo.update(*_observe(rng, X, gt[1]))
    assert first.ok
    motion = invert_pose(gt[0]) @ first.T_wc
    empty = vo.update(np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros(0, dtype=bool))
    assert not empty.ok and empty.n_common == 0 and empty.n_inliers == 0
    np.testing.assert_allclose(empty.T_wc, first.T_wc @ motion, atol=1e-12)
    # the empty step kept the reference (step 0): the next step is fitted against it, exactly
    again = vo.update(*_observe(rng, X, gt[3]))
    assert again.ok and again.n_inliers >= 30
    np.testing.assert_allclose(again.T_wc, gt[3], atol=1e-9)
    # a step whose features share no id with the reference fails; they join it at the predicted pose
    ids, xyz, valid = _observe(rng, X, gt[4])
    lost = vo.update(ids + 10**6, xyz, valid)  # renamed: all new features
    assert not lost.ok and lost.n_common == 0
    ids, xyz, valid = _observe(rng, X, gt[4])
    back = vo.update(ids + 10**6, xyz, valid)
    assert back.ok and back.n_inliers >= 30
    relative = invert_pose(lost.T_wc) @ back.T_wc
    np.testing.assert_allclose(relative, np.eye(4), atol=1e-12)


def test_new_features_alone_join_the_reference_and_its_own_still_fit():
    """A step of only new ids (a tracker's fresh queries, sent alone) is predicted and its features are
    placed into the reference there; the reference keeps its own, so a later step of the old ids alone is
    fitted against them exactly, and one of both is fitted on both."""
    rng = np.random.default_rng(4)
    X = _room_points(rng, 3000)
    gt = _camera_path(5)
    vo = FeatureOdometry(gt[0], OdometryConfig(), seed=0)
    vo.update(*_observe(rng, X, gt[0]))
    assert vo.update(*_observe(rng, X, gt[1])).ok
    own = vo.state.key_ids.copy()
    ids, xyz, valid = _observe(rng, X, gt[2])
    new = vo.update(ids + 10**6, xyz, valid)
    predicted = gt[1] @ invert_pose(gt[0]) @ gt[1]  # one step of the fitted motion
    assert not new.ok and new.n_common == 0
    np.testing.assert_allclose(new.T_wc, predicted, atol=1e-12)
    key = vo.state.key_ids
    assert (
        np.isin(own, key).all()
        and np.isin(ids[valid] + 10**6, key).all()
        and key.size == own.size + valid.sum()
    )
    assert np.all(np.diff(key) > 0)
    # the new features sit where the predicted pose put them, in the reference's frame
    placed = vo.state.key_xyz[np.isin(key, ids[valid] + 10**6)]
    order = np.argsort(ids[valid])
    expected = transform_points(invert_pose(gt[0]) @ predicted, xyz[valid][order])
    np.testing.assert_allclose(placed, expected, atol=1e-12)
    saved = vo.state  # frozen: the same reference for both probes below
    old_only = vo.update(*_observe(rng, X, gt[3]))
    assert old_only.ok and old_only.n_common >= 30
    np.testing.assert_allclose(old_only.T_wc, gt[3], atol=1e-9)
    vo.state = saved
    i_old, xyz_old, v_old = _observe(rng, X, gt[3])
    i_new, xyz_new, v_new = _observe(rng, X, gt[3])
    both = vo.update(
        np.concatenate([i_old[v_old], i_new[v_new] + 10**6]),
        np.concatenate([xyz_old[v_old], xyz_new[v_new]]),
        np.ones(v_old.sum() + v_new.sum(), bool),
    )
    n_own, n_new = np.isin(i_old[v_old], own).sum(), np.isin(i_new[v_new], ids[valid]).sum()
    assert both.ok and n_own >= 30 and n_new >= 30 and both.n_common == n_own + n_new


def test_only_new_ids_every_step_grow_the_reference_for_keyframe_steps_at_most():
    """An agent that never sends an id twice: each step joins the reference until it holds
    ``keyframe_steps`` steps' worth, then that step's features become it (it used to grow all episode)."""
    rng = np.random.default_rng(6)
    X = _room_points(rng, 3000)
    gt = _camera_path(130)
    cfg = OdometryConfig(keyframe_steps=20)
    vo = FeatureOdometry(gt[0], cfg, seed=0)
    sizes, ages = [], []
    for k in range(130):
        ids, xyz, valid = _observe(rng, X, gt[k], n_slots=16)
        step = vo.update(ids + k * 10**5, xyz, valid)  # ids never repeat
        assert k == 0 or (not step.ok and step.n_common == 0)
        sizes.append(vo.state.key_ids.size)
        ages.append(vo.state.key_age)
    assert max(ages) == cfg.keyframe_steps - 1 and ages.count(0) == 1 + (130 - 1) // cfg.keyframe_steps
    assert max(sizes) == cfg.keyframe_steps * 16  # 16 valid slots per step: the bound is reached, not passed


def test_poses_stay_rigid_through_long_fallback_runs():
    """Alternating good fits and constant-velocity steps must not let R drift off SO(3) (it used to grow ~3x
    per failed step after a good one, until the pose checks of the metrics rejected it)."""
    rng = np.random.default_rng(5)
    X = _room_points(rng, 3000)
    gt = _camera_path(400)
    vo = FeatureOdometry(gt[0], OdometryConfig(keyframe_steps=1), seed=0)
    empty = (np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros(0, dtype=bool))
    worst = 0.0
    for k in range(400):  # two fitted steps, then one without features
        step = vo.update(*_observe(rng, X, gt[k])) if k % 3 != 2 else vo.update(*empty)
        R = step.T_wc[:3, :3]
        worst = max(worst, float(np.abs(R.T @ R - np.eye(3)).max()))
    assert worst < 1e-12


@pytest.mark.parametrize(
    ("ids", "xyz", "valid", "match"),
    [
        (np.arange(4), np.zeros((4, 2)), np.ones(4, bool), r"xyz_cam must be a real array of shape \(4, 3\)"),
        (np.arange(4), np.zeros((3, 3)), np.ones(4, bool), r"shape \(4, 3\)"),
        (np.arange(4), np.zeros((4, 3)), np.ones(3, bool), r"valid must be a bool array of shape \(4,\)"),
        (np.arange(4), np.zeros((4, 3)), np.ones(4), "valid must be a bool array"),
        (np.arange(4.0), np.zeros((4, 3)), np.ones(4, bool), "ids must be a 1-D integer array"),
        (np.array([0, 1, 1, 2]), np.zeros((4, 3)), np.ones(4, bool), r"duplicate valid ids \[1\]"),
        (np.arange(4), np.array([[0, 0, 1]] * 3 + [[np.inf, 0, 1]]), np.ones(4, bool), "valid slots 3"),
    ],
)
def test_bad_features_name_the_problem(ids, xyz, valid, match):
    vo = FeatureOdometry(np.eye(4), OdometryConfig(), seed=0)
    with pytest.raises(EtsimError, match=match):
        vo.update(ids, xyz, valid)


def test_invalid_slots_may_hold_anything():
    vo = FeatureOdometry(np.eye(4), OdometryConfig(), seed=0)
    ids = np.array([0, 1, 1, 7])
    xyz = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 2.0], [np.nan, np.nan, np.nan], [np.inf, 0, 0]])
    step = vo.update(ids, xyz, np.array([True, True, False, False]))
    assert step.ok and np.array_equal(step.T_wc, np.eye(4))


def test_config_and_initial_pose_are_checked():
    with pytest.raises(ConfigError, match="threshold_m"):
        validate(OdometryConfig, {"threshold_m": -1.0}, "vo")
    with pytest.raises(ConfigError, match="unknown key 'iters'"):
        validate(OdometryConfig, {"iters": 10}, "vo")
    with pytest.raises(EtsimError, match="T_wc0"):
        FeatureOdometry(np.eye(3), OdometryConfig(), seed=0)
    assert OdometryConfig().model_dump() == {
        "threshold_m": 0.02,
        "iterations": 100,
        "min_inliers": 8,
        "keyframe_steps": 48,
        "keyframe_min_overlap": 0.5,
        "velocity_steps": 12,
    }


def test_keyframe_is_renewed_after_keyframe_steps():
    rng = np.random.default_rng(4)
    X = _room_points(rng, 3000)
    gt = _camera_path(12)
    vo = FeatureOdometry(gt[0], OdometryConfig(keyframe_steps=5, keyframe_min_overlap=0.0), seed=0)
    ages = []
    for T_wc in gt:
        vo.update(*_observe(rng, X, T_wc))
        ages.append(vo.state.key_age)
    assert ages == [0, 1, 2, 3, 4, 0, 1, 2, 3, 4, 0, 1]


def test_pose_root_composes_back_to_the_motion():
    rng = np.random.default_rng(8)
    R, t = _random_transform(rng)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    for n in (1, 2, 6, 48):
        M = pose_root(T, n)
        np.testing.assert_allclose(np.linalg.matrix_power(M, n), T, atol=1e-10)
        angle = np.linalg.norm(Rotation.from_matrix(M[:3, :3]).as_rotvec())
        assert angle == pytest.approx(np.linalg.norm(Rotation.from_matrix(R).as_rotvec()) / n, rel=1e-9)


def test_velocity_after_a_gap_is_the_gap_motion_per_step():
    """A fit after steps without features sets the velocity to the motion since the last fit over those
    steps (it used to take the whole gap's prediction error, here six steps of motion against a prediction
    of standing still, as one step's motion)."""
    rng = np.random.default_rng(9)
    X = _room_points(rng, 3000)
    gt = _camera_path(10)
    vo = FeatureOdometry(gt[0], OdometryConfig(), seed=0)
    empty = (np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros(0, dtype=bool))
    vo.update(*_observe(rng, X, gt[0]))
    for _ in range(1, 6):  # five steps with nothing: predicted standing still (no fit yet)
        assert not vo.update(*empty).ok
    fitted = vo.update(*_observe(rng, X, gt[6]))
    assert fitted.ok
    np.testing.assert_allclose(fitted.T_wc, gt[6], atol=1e-9)
    predicted = vo.update(*empty)
    expected = gt[6] @ pose_root(invert_pose(gt[0]) @ gt[6], 6)
    np.testing.assert_allclose(predicted.T_wc, expected, atol=1e-9)
    step = invert_pose(gt[6]) @ predicted.T_wc  # about one step of the path, not six
    true_step = invert_pose(gt[6]) @ gt[7]
    assert np.linalg.norm(step[:3, 3] - true_step[:3, 3]) < 0.1 * np.linalg.norm(true_step[:3, 3])


def test_velocity_spans_the_fits_of_velocity_steps():
    """The fallback velocity is the motion from the oldest fit of the last ``velocity_steps`` steps to the
    newest, per step: one fit 1 cm off puts all of its error into the velocity over one step, a quarter
    over four, so the prediction two steps on is about 3 cm off against 1.5 cm."""
    empty = (np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros(0, dtype=bool))
    gt = _camera_path(12)
    off = make_pose(np.eye(3), np.array([0.01, 0.0, 0.0]))
    errors = {}
    for span in (1, 4):
        rng = np.random.default_rng(10)
        X = _room_points(rng, 3000)
        vo = FeatureOdometry(gt[0], OdometryConfig(velocity_steps=span), seed=0)
        for k in range(8):
            assert vo.update(*_observe(rng, X, gt[k])).ok
        fitted = vo.update(*_observe(rng, X, gt[8] @ off))
        np.testing.assert_allclose(fitted.T_wc, gt[8] @ off, atol=1e-9)
        velocity = pose_root(invert_pose(gt[8 - span]) @ fitted.T_wc, span)
        vo.update(*empty)
        predicted = vo.update(*empty)
        np.testing.assert_allclose(predicted.T_wc, fitted.T_wc @ velocity @ velocity, atol=1e-9)
        errors[span] = np.linalg.norm(predicted.T_wc[:3, 3] - gt[10][:3, 3])
    assert errors[1] == pytest.approx(0.03, abs=0.003) and errors[4] == pytest.approx(0.015, abs=0.003)
