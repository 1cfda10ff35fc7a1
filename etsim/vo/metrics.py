"""Drift metrics of an estimated camera trajectory against ground truth, as evo defines them.

Pure functions over (T, 4, 4) camera-to-world poses sampled at the same timestamps (pose i of ``gt`` and
``est`` belong together; no association is done here). Translations are in metres, angles in degrees.
Where evo defines a metric (ATE/APE, RPE) the definition and the numbers are evo's (``evo/core``,
checked against evo in the tests to 1e-6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from etsim.errors import EtsimError
from etsim.geometry import invert_pose
from etsim.vo.alignment import umeyama
from etsim.vo.checks import as_poses, as_times

#: Default RPE segment length. KITTI scores 100-800 m segments of kilometre drives and TartanAir 5-40 m;
#: a room-scale episode travels a few metres (2-10 m in 10 s), and 0.5 m is 5-25 % of that: long enough to
#: average per-step tracking noise, short enough to give hundreds of all-pairs segments per episode.
RPE_DELTA_M = 0.5

#: evo's default ``rel_delta_tol``: a segment is accepted if its path length is within 10 % of delta.
RPE_REL_DELTA_TOL = 0.1


def _pair(gt: object, est: object) -> tuple[np.ndarray, np.ndarray]:
    """Check ``gt`` and ``est`` as matched non-empty (T, 4, 4) pose arrays."""
    gt, est = as_poses(gt, "gt"), as_poses(est, "est")
    if gt.shape != est.shape or gt.shape[0] == 0:
        raise EtsimError(
            f"gt and est must hold the same non-zero number of poses, got {gt.shape} {est.shape}"
        )
    return gt, est


def _accumulated_distances(T_wc: np.ndarray) -> np.ndarray:
    """Path length from pose 0 to each pose (T,), summed as evo's ``geometry.accumulated_distances``."""
    p = T_wc[:, :3, 3]
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(p[:-1] - p[1:], axis=1))))


def path_length(T_wc: np.ndarray) -> float:
    """Arc length of the camera centres (metres): ``sum_i ||p_{i+1} - p_i||`` (evo ``path_length``)."""
    return float(_accumulated_distances(as_poses(T_wc, "T_wc"))[-1])


def ate_rmse(gt: np.ndarray, est: np.ndarray, align: Literal["se3", "sim3", "none"] = "se3") -> float:
    """Absolute trajectory error: RMSE (metres) of camera centres after aligning ``est`` onto ``gt``.

    evo's APE, translation part: ``e_i = p_i^gt - (s R p_i^est + t)``, ``sqrt(mean ||e_i||²)``, with
    ``(R, t, s)`` from Umeyama on all positions (``est.align(ref)``; ``"se3"`` = ``evo_ape -a``,
    ``"sim3"`` = ``-as`` for monocular scale, ``"none"`` = raw). Collinear paths have many equally good
    alignments; the RMSE is the same for all of them.
    """
    gt, est = _pair(gt, est)
    p_gt, p_est = gt[:, :3, 3], est[:, :3, 3]
    if align == "none":
        aligned = p_est
    elif align in ("se3", "sim3"):
        R, t, s = umeyama(p_est, p_gt, with_scale=align == "sim3")
        aligned = s * p_est @ R.T + t
    else:
        raise EtsimError(f"ate_rmse: align must be 'se3', 'sim3' or 'none', got {align!r}")
    return float(np.sqrt(np.mean(np.sum((p_gt - aligned) ** 2, axis=1))))


def rpe_pairs(T_wc: np.ndarray, delta_m: float, rel_delta_tol: float = RPE_REL_DELTA_TOL) -> np.ndarray:
    """Index pairs (K, 2) ``(i, j)`` whose path length apart is ``delta_m``, as evo's all-pairs filter.

    evo ``filters.filter_pairs_by_path(all_pairs=True)``: for every start ``i``, ``j > i`` minimises
    ``|(d_j - d_i) - delta|`` over the accumulated distance ``d`` (first such ``j`` on ties), and the pair
    is kept if that is at most ``delta * rel_delta_tol``. Found by binary search on the monotone ``d``
    instead of evo's O(T²) scan.
    """
    d = _accumulated_distances(as_poses(T_wc, "T_wc"))
    n = d.size
    if n < 2:
        return np.zeros((0, 2), dtype=np.int64)
    i = np.arange(n - 1)

    def gap(j: np.ndarray) -> np.ndarray:
        """The ``(d_j - d_i) - delta`` of evo for each start, with j clipped into range."""
        return (d[np.minimum(j, n - 1)] - d[i]) - delta_m

    k = np.maximum(np.searchsorted(d, d[i] + delta_m, side="left"), i + 1)
    # Align k with evo's rounding: k = first j > i with gap(j) >= 0.
    k = np.where((k - 1 > i) & (gap(k - 1) >= 0), k - 1, k)
    k = np.where((k < n) & (gap(k) < 0), k + 1, k)
    has_up, has_low = k < n, k - 1 > i
    err_up = np.where(has_up, np.abs(gap(k)), np.inf)
    err_low = np.where(has_low, np.abs(gap(k - 1)), np.inf)
    # The lower candidate's first index with the same distance (a stationary stretch), as argmin takes.
    low = np.maximum(np.searchsorted(d, d[np.maximum(k - 1, 0)], side="left"), i + 1)
    j = np.where(err_low <= err_up, low, k)
    keep = np.minimum(err_low, err_up) <= delta_m * rel_delta_tol
    return np.stack([i[keep], j[keep]], axis=1)


def _relative_errors(gt: np.ndarray, est: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-pair TUM RGB-D relative error ``E = inv(inv(Q_i) Q_j) inv(P_i) P_j``: (metres, degrees), (K,)."""
    Q_rel = invert_pose(gt[pairs[:, 0]]) @ gt[pairs[:, 1]]
    P_rel = invert_pose(est[pairs[:, 0]]) @ est[pairs[:, 1]]
    E = invert_pose(Q_rel) @ P_rel
    trans = np.linalg.norm(E[:, :3, 3], axis=1)
    rot = np.degrees(Rotation.from_matrix(E[:, :3, :3]).magnitude()) if len(E) else np.zeros(0)
    return trans, rot


@dataclass(frozen=True)
class RPEResult:
    """RMSE of the relative pose error over ``n_pairs`` segments; NaN when no segment fits the path."""

    trans_m: float
    rot_deg: float
    n_pairs: int


def rpe(
    gt: np.ndarray,
    est: np.ndarray,
    delta_m: float = RPE_DELTA_M,
    rel_delta_tol: float = RPE_REL_DELTA_TOL,
    pairs_from: Literal["gt", "est"] = "gt",
) -> RPEResult:
    """Relative pose error over segments ``delta_m`` metres of path long: translation (m), rotation (deg).

    evo's RPE with ``delta_unit=m``, ``all_pairs=True`` and ``rel_delta_tol`` (:func:`rpe_pairs`); per
    pair ``E = inv(inv(Q_i) Q_j) inv(P_i) P_j`` (Q = gt, P = est), error ``||t_E||`` and the angle of
    ``R_E``; the RMSE over pairs is returned (evo's ``rmse`` statistic). Pairs are chosen on the ground
    truth path by default (``evo_rpe --pairs_from_reference``), so the segments scored do not depend
    on the estimate being scored; ``pairs_from="est"`` is evo's default. No alignment is needed: the
    error is invariant to a rigid transform of either trajectory.
    """
    gt, est = _pair(gt, est)
    if not delta_m > 0 or not rel_delta_tol >= 0:
        raise EtsimError(f"rpe: need delta_m > 0 and rel_delta_tol >= 0, got {delta_m}, {rel_delta_tol}")
    if pairs_from not in ("gt", "est"):
        raise EtsimError(f"rpe: pairs_from must be 'gt' or 'est', got {pairs_from!r}")
    pairs = rpe_pairs(gt if pairs_from == "gt" else est, delta_m, rel_delta_tol)
    if len(pairs) == 0:
        return RPEResult(math.nan, math.nan, 0)
    trans, rot = _relative_errors(gt, est, pairs)
    return RPEResult(float(np.sqrt(np.mean(trans**2))), float(np.sqrt(np.mean(rot**2))), len(pairs))


def _end_error(gt: np.ndarray, est: np.ndarray) -> tuple[float, float, float]:
    """End-pose error after aligning the first poses: (metres, degrees, GT path length in metres)."""
    trans, rot = _relative_errors(gt, est, np.array([[0, gt.shape[0] - 1]]))
    return float(trans[0]), float(rot[0]), float(_accumulated_distances(gt)[-1])


def end_point_drift_pct(gt: np.ndarray, est: np.ndarray) -> float:
    """End-point drift in % of the GT path length: ``100 ||p_N^est' - p_N^gt|| / L``, NaN if L = 0.

    ``est'`` is ``est`` with its first pose moved onto the first GT pose (evo ``--align_origin``);
    the distance equals the translational RPE of the pair (first, last).
    """
    trans, _, length = _end_error(*_pair(gt, est))
    return 100.0 * trans / length if length > 0 else math.nan


def rotation_drift_deg_per_m(gt: np.ndarray, est: np.ndarray) -> float:
    """Rotation drift in degrees per metre of GT path: angle of ``R_N^gt^T R_N^est'`` / L, NaN if L = 0.

    ``est'`` as in :func:`end_point_drift_pct` (first poses aligned); the angle is that of the
    rotational RPE of the pair (first, last).
    """
    _, rot, length = _end_error(*_pair(gt, est))
    return rot / length if length > 0 else math.nan


def trajectory_metrics(
    t: np.ndarray, gt: np.ndarray, est: np.ndarray, rpe_delta_m: float = RPE_DELTA_M
) -> dict[str, float | int]:
    """All drift metrics of one episode as a JSON-ready dict of Python numbers.

    Keys: ``ATE_rmse_m`` (SE(3)-aligned), ``RPE_trans_m``, ``RPE_rot_deg`` (RMSE over ``rpe_delta_m``
    segments, GT pairs; NaN if the path is shorter), ``RPE_pairs``, ``drift_pct``,
    ``rot_drift_deg_per_m``, ``path_length_m`` (GT), ``duration_s``, ``n_poses``. ``t`` (T,) seconds,
    strictly increasing, is checked against the poses.
    """
    gt, est = _pair(gt, est)
    t = as_times(t, "t", gt.shape[0])
    rel = rpe(gt, est, rpe_delta_m)
    return {
        "ATE_rmse_m": ate_rmse(gt, est, "se3"),
        "RPE_trans_m": rel.trans_m,
        "RPE_rot_deg": rel.rot_deg,
        "RPE_pairs": rel.n_pairs,
        "drift_pct": end_point_drift_pct(gt, est),
        "rot_drift_deg_per_m": rotation_drift_deg_per_m(gt, est),
        "path_length_m": path_length(gt),
        "duration_s": float(t[-1] - t[0]),
        "n_poses": int(gt.shape[0]),
    }
