"""Feature-tracking metrics: DeepEvT-compatible 2D, E-3DTrack-compatible 3D, named after the definition used.

All functions are pure (arrays in, floats out) and work on one sequence; ``mean_over_sequences`` averages
sequences as DeepEvT's ``benchmark.py``, ETAP and E-3DTrack's ``calMetric.py`` do (plain mean per key).

2D errors follow DeepEvT's ``compute_tracking_errors`` (ported below as :func:`compute_tracking_errors`):
per track, the GT rows are cropped to the prediction's time span when the GT outlasts it, the prediction is
interpolated linearly at the GT times (extrapolated outside its span), and ``err[i]`` is the L2 error at GT
sample ``i + 1`` (the initial sample, where the tracker is seeded, is dropped). At threshold ``d`` let ``k``
be the first ``i`` with ``err[i] > d``: the conservative end index is ``idx_end = k - 1`` (``0`` when
``k <= 1``, ``-1`` = last sample when nothing fails) and the relative feature age is
``fa_rel = 0`` if ``idx_end == 0`` (either of the first two samples after the initial one fails), else
``(t[idx_end] - t[0]) / (t[-1] - t[0])``. So a track whose first failing GT sample is ``s >= 3`` gets
``(t[s-2] - t[0]) / (t[-1] - t[0])``, one sample short of its last good one, and a track that never fails 1.
A track with fewer than two GT samples in the prediction span is skipped (counted nowhere), as in DeepEvT.

3D errors follow E-3DTrack's ``metric_3d``: ``E[s, n]`` is the L2 error of track ``n`` at step ``s`` of the
``T`` steps given, which are the steps *after* the initial one (E-3DTrack's ``pos_3d_{pred,gt}.npy``).

=========================  ==================================================================================
Key                        Definition
=========================  ==================================================================================
``FA_{d}px`` (2, 3, 5)     Paper FA: mean over all evaluated tracks of DeepEvT's ``fa_rel`` at ``d`` px,
                           zeros included (equals DeepEvT's inlier ratio x FA at that one threshold).
``TFR_{d}px``              Paper TFR: mean over tracks of the fraction of GT samples after the initial one
                           with ``err <= d`` px (not necessarily contiguous).
``RMSE_2D``                True RMSE (px): ``sqrt(mean(err**2))`` over all tracks' GT samples after the
                           initial one, pooled.
``DeepEvT_FA_5px``         ``benchmark.py`` ``age_5_mu``: mean ``fa_rel`` over tracks with ``fa_rel > 0`` at
                           5 px; 0 when no track has ``fa_rel > 0``.
``DeepEvT_TE_5px``         ``te_5_mu`` (px): mean over tracks with ``fa_rel > 0`` at 5 px of the mean of
                           ``err[1 : idx_end + 1]`` (``err[1:]`` if it never fails); 0 when no track has one.
``DeepEvT_inlier_ratio``   ``inliers_mu``: mean over ``d = 1..31`` px of the fraction of tracks with
                           ``fa_rel > 0`` (DeepEvT's "tracked-feature ratio").
``DeepEvT_FA``             ``age_mu``: mean over ``d = 1..31`` px of the mean ``fa_rel`` over tracks with
                           ``fa_rel > 0`` (0 at a ``d`` where there is none).
``DeepEvT_expected_FA``    ``expected_age``: mean over ``d = 1..31`` px of inlier ratio(d) x FA(d).
``FA_{r}m`` (0.10, ...)    E-3DTrack / paper FA: mean over tracks of ``idx_end / T``, ``idx_end`` = first step
                           with ``E > r`` m, or ``T`` when none does. E-3DTrack's quirk is kept: a track
                           whose only failing step is step 0 counts as never failing (``idx_end = T``).
``TFR_{r}m``               E-3DTrack ``fs`` / paper TFR: mean over tracks of ``count(E <= r) / T``.
``E3DTrack_RMSE``          E-3DTrack's "rmse" (m): ``mean(E[E < 5 m])``, a mean L2 error with errors of 5 m
                           or more dropped, not a root mean square; NaN when every error is dropped.
``RMSE_3D``                True RMSE (m): ``sqrt(mean(E**2))`` over all steps and tracks, nothing dropped.
=========================  ==================================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.interpolate import interp1d

from etsim.errors import EtsimError

#: ``benchmark.py``'s ``error_threshold_range = np.arange(1, 32, 1)``, in px.
DEEPEVT_THRESHOLDS_PX = tuple(range(1, 32))
#: The threshold of DeepEvT's headline "FA @5px" and "TE", in px.
DEEPEVT_HEADLINE_PX = 5
#: E-3DTrack's "rmse" drops errors at or above this many metres (``tracking_error < 5e3`` in mm).
E3DTRACK_OUTLIER_M = 5.0

#: One per-track result of DeepEvT's error computation: GT times (M,) and errors at GT samples 1.. (M-1,).
_TrackErrors = tuple[np.ndarray, np.ndarray]


class MetricInputError(EtsimError, ValueError):
    """Tracks handed to a metric are empty, misshapen, mismatched or non-finite; the message says which."""


def rows_from_tracks(t: np.ndarray, xy: np.ndarray, visible: np.ndarray | None = None) -> np.ndarray:
    """DeepEvT ``id t x y`` rows (M, 4) from dense tracks ``t (T,)``, ``xy (T, N, 2)``, time-major.

    Samples where ``visible`` (T, N) is False are left out, so they count as absent GT rows.
    """
    t = _check_times("t", t, min_len=1)
    xy = _check_points("xy", xy, len(t), 2, visible=visible)
    n_tracks = xy.shape[1]
    ids = np.broadcast_to(np.arange(n_tracks, dtype=float), (len(t), n_tracks))
    times = np.broadcast_to(t[:, None], (len(t), n_tracks))
    rows = np.column_stack([ids.ravel(), times.ravel(), xy.reshape(-1, 2)])
    return rows if visible is None else rows[np.asarray(visible).ravel()]


def tracks_from_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dense ``(t (T,), xy (T, N, 2), visible (T, N))`` from DeepEvT ``id t x y`` rows; inverse of the above.

    ``t`` holds every distinct row time, column ``n`` is track id ``n`` (``N = max id + 1``), and samples
    without a row are NaN with ``visible`` False.
    """
    rows = _check_rows("rows", rows)
    ids = rows[:, 0]
    if np.any(ids < 0) or np.any(ids != np.round(ids)):
        raise MetricInputError(
            f"rows: track ids (column 0) must be non-negative integers, got {np.unique(ids)}"
        )
    ids = ids.astype(int)
    t, t_index = np.unique(rows[:, 1], return_inverse=True)
    n_tracks = ids.max() + 1
    if np.unique(t_index * n_tracks + ids).size != len(rows):
        raise MetricInputError("rows: some track id has two rows at the same time")
    xy = np.full((len(t), n_tracks, 2), np.nan)
    visible = np.zeros((len(t), n_tracks), dtype=bool)
    xy[t_index, ids] = rows[:, 2:]
    visible[t_index, ids] = True
    return t, xy, visible


def compute_tracking_errors(
    pred_rows: np.ndarray, gt_rows: np.ndarray, thr: float, asynchronous: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Port of DeepEvT's ``utils/track_utils.compute_tracking_errors``: per-track ``fa_rel`` and ``te``.

    Same semantics (see the module docstring), one ``fa_rel`` per predicted id with two GT rows in its span
    and one ``te`` per nonzero ``fa_rel``. ``asynchronous`` holds the last prediction until the GT's end
    instead of cropping the GT. DeepEvT's own default is ``asynchronous=True``; ``benchmark.py`` passes False.
    One deviation: a predicted id without any GT row is skipped, where DeepEvT raises ``IndexError``.
    """
    return _ages_and_errors(_track_errors(pred_rows, gt_rows, asynchronous), thr)


def metrics_2d_rows(
    pred_rows: np.ndarray, gt_rows: np.ndarray, thresholds: Sequence[float] = (2, 3, 5)
) -> dict[str, float]:
    """The 2D metrics of the module table from DeepEvT ``id t x y`` rows, argument order as DeepEvT's.

    ``benchmark.py``'s shift of the prediction times onto the GT's first time is not applied.
    """
    thresholds = _check_thresholds(thresholds)
    tracks = _track_errors(pred_rows, gt_rows, asynchronous=False)
    if not tracks:
        raise MetricInputError("no predicted track has two GT samples inside its prediction time span")
    out: dict[str, float] = {}
    for d in thresholds:
        ages, _ = _ages_and_errors(tracks, d)
        out[f"FA_{d:g}px"] = float(np.mean(ages))
    for d in thresholds:
        out[f"TFR_{d:g}px"] = float(np.mean([np.mean(err <= d) for _, err in tracks]))
    all_errors = np.concatenate([err for _, err in tracks])
    out["RMSE_2D"] = float(np.sqrt(np.mean(all_errors**2)))
    ages, track_errors = _ages_and_errors(tracks, DEEPEVT_HEADLINE_PX)
    tracked = ages > 0
    out["DeepEvT_FA_5px"] = float(np.mean(ages[tracked])) if tracked.any() else 0.0
    out["DeepEvT_TE_5px"] = float(np.mean(track_errors)) if tracked.any() else 0.0
    inlier_ratios, nonzero_ages = [], []
    for d in DEEPEVT_THRESHOLDS_PX:
        ages, _ = _ages_and_errors(tracks, d)
        tracked = ages > 0
        inlier_ratios.append(np.mean(tracked))
        nonzero_ages.append(np.mean(ages[tracked]) if tracked.any() else 0.0)
    out["DeepEvT_inlier_ratio"] = float(np.mean(inlier_ratios))
    out["DeepEvT_FA"] = float(np.mean(nonzero_ages))
    out["DeepEvT_expected_FA"] = float(np.mean(np.array(inlier_ratios) * np.array(nonzero_ages)))
    return out


def metrics_2d(
    gt_t: np.ndarray,
    gt_xy: np.ndarray,
    pred_t: np.ndarray,
    pred_xy: np.ndarray,
    thresholds: Sequence[float] = (2, 3, 5),
    *,
    gt_visible: np.ndarray | None = None,
) -> dict[str, float]:
    """The 2D metrics of the module table for dense tracks, in the same point order, via the DeepEvT port.

    ``gt_t (T,)`` s, ``gt_xy (T, N, 2)`` px, ``pred_t (Tp,)``, ``pred_xy (Tp, N, 2)``; predictions may sit at
    other times than the GT. GT samples where ``gt_visible (T, N)`` is False are absent rows (NaN allowed
    there): a track is scored from its first visible sample on, over its visible samples only.
    """
    gt_t = _check_times("gt_t", gt_t, min_len=2)
    pred_t = _check_times("pred_t", pred_t, min_len=2)
    gt_xy = _check_points("gt_xy", gt_xy, len(gt_t), 2, visible=gt_visible)
    pred_xy = _check_points("pred_xy", pred_xy, len(pred_t), 2)
    if pred_xy.shape[1] != gt_xy.shape[1]:
        raise MetricInputError(
            f"pred_xy {pred_xy.shape} and gt_xy {gt_xy.shape} must hold the same number of tracks N"
        )
    return metrics_2d_rows(
        rows_from_tracks(pred_t, pred_xy), rows_from_tracks(gt_t, gt_xy, gt_visible), thresholds
    )


def metrics_3d(
    gt_xyz: np.ndarray, pred_xyz: np.ndarray, thresholds: Sequence[float] = (0.10, 0.15, 0.20)
) -> dict[str, float]:
    """E-3DTrack's 3D metrics plus a true RMSE for ``(T, N, 3)`` camera-frame positions in metres.

    The ``T`` steps are those after the initial one, as in E-3DTrack; values match its ``metric_3d`` up to
    float rounding (it works in millimetres).
    """
    thresholds = _check_thresholds(thresholds)
    gt = _check_points("gt_xyz", gt_xyz, None, 3)
    pred = _check_points("pred_xyz", pred_xyz, None, 3)
    if pred.shape != gt.shape:
        raise MetricInputError(
            f"pred_xyz {pred.shape} and gt_xyz {gt.shape} must have the same shape (T, N, 3)"
        )
    errors = np.linalg.norm(gt - pred, axis=2)
    n_steps = len(errors)
    out: dict[str, float] = {}
    for r in thresholds:
        failed = errors > r
        # E-3DTrack tests np.argwhere(failed).any(): False when step 0 is the only failing step.
        first_failure = np.where(failed[1:].any(axis=0), failed.argmax(axis=0), n_steps)
        out[f"FA_{_metre_label(r)}m"] = float(np.mean(first_failure / n_steps))
    for r in thresholds:
        out[f"TFR_{_metre_label(r)}m"] = float(np.mean((errors <= r).sum(axis=0) / n_steps))
    kept = errors[errors < E3DTRACK_OUTLIER_M]
    out["E3DTrack_RMSE"] = float(np.mean(kept)) if kept.size else float("nan")
    out["RMSE_3D"] = float(np.sqrt(np.mean(errors**2)))
    return out


def mean_over_sequences(results: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Plain mean per key over per-sequence results, as DeepEvT, ETAP and E-3DTrack average sequences."""
    if not results:
        raise MetricInputError("mean_over_sequences: got no per-sequence results")
    keys = list(results[0])
    for i, result in enumerate(results):
        if set(result) != set(keys):
            raise MetricInputError(
                f"results[{i}] has keys {sorted(result)}, results[0] has {sorted(keys)}; they must match"
            )
    return {key: float(np.mean([result[key] for result in results])) for key in keys}


def _track_errors(pred_rows: np.ndarray, gt_rows: np.ndarray, asynchronous: bool) -> list[_TrackErrors]:
    """Per predicted id, the GT times and errors that DeepEvT's ``compute_tracking_errors`` scores."""
    pred_rows = _check_rows("pred_rows", pred_rows)
    gt_rows = _check_rows("gt_rows", gt_rows)
    tracks = []
    for track_id in np.unique(pred_rows[:, 0]):
        gt = gt_rows[gt_rows[:, 0] == track_id, 1:]
        pred = pred_rows[pred_rows[:, 0] == track_id, 1:]
        if len(gt) == 0:
            continue
        if gt[-1, 0] > pred[-1, 0]:
            if asynchronous:
                pred = np.vstack([pred, [gt[-1, 0], pred[-1, 1], pred[-1, 2]]])
            else:
                gt = gt[(gt[:, 0] >= pred[:, 0].min()) & (gt[:, 0] <= pred[:, 0].max())]
        if len(gt) < 2:
            continue
        pred_at_gt = interp1d(pred[:, 0], pred[:, 1:], axis=0, fill_value="extrapolate")(gt[:, 0])
        tracks.append((gt[:, 0], np.linalg.norm(gt[:, 1:] - pred_at_gt, axis=1)[1:]))
    return tracks


def _ages_and_errors(tracks: list[_TrackErrors], thr: float) -> tuple[np.ndarray, np.ndarray]:
    """DeepEvT's relative feature age of every track and mean error of every track with a nonzero age."""
    ages, track_errors = [], []
    for t, err in tracks:
        failed = np.flatnonzero(err > thr)
        if failed.size:
            idx_end = failed[0] - 1 if failed[0] > 1 else 0
        else:
            idx_end = -1
        if idx_end == 0:
            ages.append(0.0)
            continue
        ages.append((t[idx_end] - t[0]) / (t[-1] - t[0]))
        track_errors.append(np.mean(err[1 : idx_end + 1]) if idx_end != -1 else np.mean(err[1:]))
    return np.array(ages, dtype=float), np.array(track_errors, dtype=float)


def _metre_label(r: float) -> str:
    """``0.1 -> '0.10'`` as in the results keys; more digits only where two would change the value."""
    label = f"{r:.2f}"
    return label if float(label) == r else f"{r:g}"


def _check_thresholds(thresholds: Sequence[float]) -> tuple[float, ...]:
    values = tuple(float(v) for v in thresholds)
    if not values or not all(np.isfinite(v) and v > 0 for v in values):
        raise MetricInputError(f"thresholds: need one or more positive finite values, got {thresholds}")
    return values


def _check_times(name: str, t: np.ndarray, *, min_len: int) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < min_len:
        raise MetricInputError(f"{name}: expected shape (T,) with T >= {min_len} times, got {t.shape}")
    if not np.isfinite(t).all():
        raise MetricInputError(f"{name}: times must be finite, got {t[~np.isfinite(t)][:3]}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise MetricInputError(
            f"{name}: times must increase strictly, got {t[i]} then {t[i + 1]} at index {i + 1}"
        )
    return t


def _check_points(
    name: str, points: np.ndarray, n_steps: int | None, dim: int, *, visible: np.ndarray | None = None
) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    ok = points.ndim == 3 and points.shape[1] > 0 and points.shape[2] == dim and points.shape[0] > 0
    if not ok or (n_steps is not None and points.shape[0] != n_steps):
        steps = "T>=1" if n_steps is None else n_steps
        raise MetricInputError(f"{name}: expected shape ({steps}, N>=1, {dim}), got {points.shape}")
    finite = np.isfinite(points).all(axis=2)
    if visible is not None:
        visible = np.asarray(visible)
        if visible.dtype != bool or visible.shape != points.shape[:2]:
            raise MetricInputError(
                f"visible: expected a bool array of shape {points.shape[:2]} for {name}, "
                f"got {visible.dtype} {visible.shape}"
            )
        finite |= ~visible
    if not finite.all():
        step, track = np.argwhere(~finite)[0]
        raise MetricInputError(f"{name}: non-finite value at step {step}, track {track}")
    return points


def _check_rows(name: str, rows: np.ndarray) -> np.ndarray:
    rows = np.asarray(rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 4 or len(rows) == 0:
        raise MetricInputError(
            f"{name}: expected DeepEvT rows [id, t, x, y] of shape (M>=1, 4), got {rows.shape}"
        )
    if not np.isfinite(rows).all():
        raise MetricInputError(
            f"{name}: non-finite value in row {int(np.argwhere(~np.isfinite(rows))[0, 0])}"
        )
    return rows
