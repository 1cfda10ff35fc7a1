"""Drift metrics: equal to evo's on random smooth trajectories, and to hand computations on built ones."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from evo.core import metrics as evo_metrics
from evo.core.trajectory import PoseTrajectory3D
from scipy.spatial.transform import Rotation

from etsim.errors import EtsimError
from etsim.geometry import make_pose
from etsim.vo.metrics import (
    ate_rmse,
    end_point_drift_pct,
    path_length,
    rotation_drift_deg_per_m,
    rpe,
    rpe_pairs,
    trajectory_metrics,
)

RATE_HZ = 240.0


def _smooth(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    """A smooth random curve (n, 3): a few sinusoids of random frequency and phase per axis."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    out = np.zeros((n, 3))
    for f in (1, 2, 3):
        out += scale / f * np.sin(2 * np.pi * f * s * rng.uniform(0.5, 1.5, 3) + rng.uniform(0, 2 * np.pi, 3))
    return out


def _poses(rotvecs: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(n, 4, 4) poses from rotation vectors (n, 3) and positions (n, 3)."""
    T = np.tile(np.eye(4), (len(positions), 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(rotvecs).as_matrix()
    T[:, :3, 3] = positions
    return T


def _random_pair(seed: int, n: int = 480) -> tuple[np.ndarray, np.ndarray]:
    """Smooth GT, and an estimate with random-walk drift in rotation and position under a global motion.

    The GT holds still for 20 poses in the middle (equal path distances, a tie case of evo's pair search).
    """
    rng = np.random.default_rng(seed)
    gt = _poses(_smooth(rng, n, 0.4), _smooth(rng, n, 0.8))
    gt[n // 2 : n // 2 + 20] = gt[n // 2]
    drift = _poses(np.cumsum(rng.normal(0, 1e-3, (n, 3)), 0), np.cumsum(rng.normal(0, 1e-3, (n, 3)), 0))
    world = make_pose(Rotation.random(random_state=seed).as_matrix(), rng.normal(0, 2, 3))
    return gt, world @ drift @ gt


def _evo(T: np.ndarray) -> PoseTrajectory3D:
    return PoseTrajectory3D(poses_se3=list(T), timestamps=np.arange(len(T)) / RATE_HZ)


def _evo_rpe(gt, est, relation, pairs_from_reference: bool) -> float:
    metric = evo_metrics.RPE(
        relation,
        delta=0.5,
        delta_unit=evo_metrics.Unit.meters,
        rel_delta_tol=0.1,
        all_pairs=True,
        pairs_from_reference=pairs_from_reference,
    )
    metric.process_data((_evo(gt), _evo(est)))
    return metric.get_statistic(evo_metrics.StatisticsType.rmse)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_metrics_equal_evo(seed):
    gt, est = _random_pair(seed)
    ref, traj = _evo(gt), _evo(est)
    assert path_length(gt) == pytest.approx(ref.path_length, abs=1e-9)
    for align, scale in (("se3", False), ("sim3", True)):
        aligned = copy.deepcopy(traj)
        aligned.align(ref, correct_scale=scale)
        ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
        ape.process_data((ref, aligned))
        assert ate_rmse(gt, est, align) == pytest.approx(
            ape.get_statistic(evo_metrics.StatisticsType.rmse), abs=1e-6
        )
    for pairs_from, from_ref in (("gt", True), ("est", False)):
        ours = rpe(gt, est, 0.5, 0.1, pairs_from)
        assert ours.n_pairs > 100
        trans = _evo_rpe(gt, est, evo_metrics.PoseRelation.translation_part, from_ref)
        rot = _evo_rpe(gt, est, evo_metrics.PoseRelation.rotation_angle_deg, from_ref)
        assert ours.trans_m == pytest.approx(trans, abs=1e-6)
        assert ours.rot_deg == pytest.approx(rot, abs=1e-6)


def test_pairs_equal_evo_pair_search():
    gt, _ = _random_pair(3)
    expected = evo_metrics.id_pairs_from_delta(list(gt), 0.5, evo_metrics.Unit.meters, 0.1, all_pairs=True)
    assert rpe_pairs(gt, 0.5, 0.1).tolist() == [list(p) for p in expected]


def _line(n: int = 201, step_m: float = 0.01) -> np.ndarray:
    """Camera moving along world x, ``step_m`` per pose, identity orientation."""
    positions = np.zeros((n, 3))
    positions[:, 0] = np.arange(n) * step_m
    return _poses(np.zeros((n, 3)), positions)


def test_constant_offset_has_zero_ate_after_alignment():
    gt, _ = _random_pair(4)
    offset = make_pose(Rotation.from_euler("xyz", [10, -20, 30], degrees=True).as_matrix(), [0.3, -1.0, 2.0])
    est = offset @ gt
    assert ate_rmse(gt, est, "se3") == pytest.approx(0.0, abs=1e-12)
    assert ate_rmse(gt, est, "sim3") == pytest.approx(0.0, abs=1e-12)
    shifted = gt.copy()
    shifted[:, :3, 3] += [0.03, 0.04, 0.0]
    assert ate_rmse(gt, shifted, "none") == pytest.approx(0.05, abs=1e-12)
    assert ate_rmse(gt, shifted, "se3") == pytest.approx(0.0, abs=1e-12)


def test_linear_drift_gives_known_drift_pct():
    gt = _line()  # 2 m
    est = gt.copy()
    frac = np.linspace(0.0, 1.0, len(gt))[:, None]
    est[:, :3, 3] += frac * np.array([0.0, 0.06, 0.08])  # 0.1 m at the end, growing linearly
    assert path_length(gt) == pytest.approx(2.0, abs=1e-12)
    assert end_point_drift_pct(gt, est) == pytest.approx(5.0, abs=1e-9)
    assert rotation_drift_deg_per_m(gt, est) == pytest.approx(0.0, abs=1e-12)
    # The drift is measured after moving the first estimated pose onto the first GT pose.
    assert end_point_drift_pct(gt, make_pose(np.eye(3), [5.0, 1.0, 0.0]) @ est) == pytest.approx(
        5.0, abs=1e-9
    )


def test_yaw_drift_gives_known_deg_per_m():
    gt = _line()
    rate = 3.0  # deg/m
    dist = np.arange(len(gt)) * 0.01
    est = gt.copy()
    est[:, :3, :3] = gt[:, :3, :3] @ Rotation.from_euler("z", rate * dist[:, None], degrees=True).as_matrix()
    assert rotation_drift_deg_per_m(gt, est) == pytest.approx(rate, abs=1e-9)
    assert end_point_drift_pct(gt, est) == pytest.approx(0.0, abs=1e-12)
    # Every 0.5 m segment has rotated 1.5 degrees too far.
    assert rpe(gt, est, 0.5, rel_delta_tol=1e-6).rot_deg == pytest.approx(1.5, abs=1e-9)


def test_scale_error_gives_known_rpe():
    gt = _line()
    est = gt.copy()
    est[:, :3, 3] *= 1.02
    result = rpe(gt, est, 0.5, rel_delta_tol=1e-6)  # only whole 0.5 m segments, not the shorter end ones
    assert result.n_pairs == len(gt) - 50
    assert result.trans_m == pytest.approx(0.01, abs=1e-12)
    assert result.rot_deg == 0.0


def test_short_path_and_degenerate_paths():
    gt = _line(n=21)  # 0.2 m: no 0.5 m segment
    result = rpe(gt, gt, 0.5)
    assert result.n_pairs == 0 and math.isnan(result.trans_m) and math.isnan(result.rot_deg)
    assert ate_rmse(gt, gt) == pytest.approx(0.0, abs=1e-12)  # collinear: alignment not unique, RMSE is
    still = np.tile(np.eye(4), (5, 1, 1))
    assert math.isnan(end_point_drift_pct(still, still)) and math.isnan(
        rotation_drift_deg_per_m(still, still)
    )
    assert ate_rmse(still[:1], still[:1], "sim3") == 0.0


def test_trajectory_metrics_keys_and_values():
    gt, est = _random_pair(5)
    t = np.arange(len(gt)) / RATE_HZ
    m = trajectory_metrics(t, gt, est)
    required = {
        "ATE_rmse_m",
        "RPE_trans_m",
        "RPE_rot_deg",
        "drift_pct",
        "rot_drift_deg_per_m",
        "path_length_m",
    }
    assert required <= set(m)
    assert all(isinstance(v, float | int) for v in m.values())
    assert m["ATE_rmse_m"] == ate_rmse(gt, est)
    assert m["RPE_trans_m"] == rpe(gt, est, 0.5).trans_m
    assert m["drift_pct"] == end_point_drift_pct(gt, est)
    assert m["path_length_m"] == path_length(gt)
    assert m["n_poses"] == len(gt) and m["duration_s"] == pytest.approx(t[-1])
    assert trajectory_metrics(t, gt, gt)["ATE_rmse_m"] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda t, g, e: (t, g, e[:-1]), "same non-zero number"),
        (lambda t, g, e: (t, g[:, :3], e), r"gt: expected poses of shape \(T, 4, 4\)"),
        (lambda t, g, e: (t[::-1], g, e), "not strictly increasing"),
        (lambda t, g, e: (t[:-1], g, e), r"t: expected timestamps of shape \(480,\)"),
    ],
)
def test_bad_inputs_name_the_problem(change, match):
    gt, est = _random_pair(6)
    t = np.arange(len(gt)) / RATE_HZ
    with pytest.raises(EtsimError, match=match):
        trajectory_metrics(*change(t, gt, est))


def test_bad_poses_name_index():
    gt, est = _random_pair(7)
    est[3, 0, 0] = np.nan
    with pytest.raises(EtsimError, match="est: NaN or inf in poses 3"):
        ate_rmse(gt, est)
    est[3] = np.eye(4)
    est[5, :3, :3] *= 2.0
    with pytest.raises(EtsimError, match="est: rotation part is not a proper rotation in poses 5"):
        rpe(gt, est)
    with pytest.raises(EtsimError, match="align must be"):
        ate_rmse(gt, gt, "procrustes")
