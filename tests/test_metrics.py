"""Tracking metrics against hand-computed answers and against a transcript of DeepEvT's own code."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import interp1d

from etsim.errors import EtsimError
from etsim.eval.metrics import (
    MetricInputError,
    compute_tracking_errors,
    mean_over_sequences,
    metrics_2d,
    metrics_2d_rows,
    metrics_3d,
    rows_from_tracks,
    tracks_from_rows,
)

T11 = np.arange(11.0)  # GT at t = 0..10 s


def _gt_line(t: np.ndarray, n: int = 1) -> np.ndarray:
    """(T, n, 2) GT moving 1 px/s right, tracks 20 px apart."""
    xy = np.zeros((len(t), n, 2))
    xy[:, :, 0] = 10.0 + t[:, None]
    xy[:, :, 1] = 20.0 * np.arange(n)[None, :] + 30.0
    return xy


def _offset_y(gt_xy: np.ndarray, errors_by_track: list[list[float]]) -> np.ndarray:
    """Prediction = GT shifted in y by the given per-sample error of each track (so L2 error = that value)."""
    pred = gt_xy.copy()
    pred[:, :, 1] += np.array(errors_by_track).T
    return pred


def _deepevt_reference(pred_track_data, gt_track_data, asynchronous, error_threshold):
    """Near-verbatim transcript of DeepEvT's utils/track_utils.compute_tracking_errors (HEAD fd09bce)."""
    fa_rel_arr, te_arr = [], []
    for track_idx in np.unique(pred_track_data[:, 0]):
        gt_track_data_curr = gt_track_data[gt_track_data[:, 0] == track_idx, 1:]
        pred_track_data_curr = pred_track_data[pred_track_data[:, 0] == track_idx, 1:]
        if asynchronous:
            if gt_track_data_curr[-1, 0] > pred_track_data_curr[-1, 0]:
                last = [gt_track_data_curr[-1, 0], pred_track_data_curr[-1, 1], pred_track_data_curr[-1, 2]]
                pred_track_data_curr = np.concatenate([pred_track_data_curr, np.array(last).reshape((1, 3))])
        else:
            if gt_track_data_curr[-1, 0] > pred_track_data_curr[-1, 0]:
                gt_time_mask = np.logical_and(
                    gt_track_data_curr[:, 0] >= np.min(pred_track_data_curr[:, 0]),
                    gt_track_data_curr[:, 0] <= np.max(pred_track_data_curr[:, 0]),
                )
                gt_track_data_curr = gt_track_data_curr[gt_time_mask, :]
        gt_track_data_curr_cropped = gt_track_data_curr
        if gt_track_data_curr_cropped.shape[0] < 2:
            continue
        x_interp = interp1d(pred_track_data_curr[:, 0], pred_track_data_curr[:, 1], fill_value="extrapolate")
        y_interp = interp1d(pred_track_data_curr[:, 0], pred_track_data_curr[:, 2], fill_value="extrapolate")
        pred_x = x_interp(gt_track_data_curr_cropped[:, 0]).reshape((-1, 1))
        pred_y = y_interp(gt_track_data_curr_cropped[:, 0]).reshape((-1, 1))
        tracking_error = gt_track_data_curr_cropped[:, 1:] - np.concatenate([pred_x, pred_y], axis=1)
        tracking_error = np.linalg.norm(tracking_error[1:, :], axis=1).reshape((-1,))
        if (tracking_error > error_threshold).any():
            idx_end = int(np.min(np.argwhere(tracking_error > error_threshold)))
            idx_end = idx_end - 1 if idx_end > 1 else 0
        else:
            idx_end = -1
        if idx_end == 0:
            fa_rel_arr.append(0)
        else:
            fa = gt_track_data_curr_cropped[idx_end, 0] - gt_track_data_curr_cropped[0, 0]
            fa_rel_arr.append(fa / (gt_track_data_curr[-1, 0] - gt_track_data_curr[0, 0]))
            if idx_end != -1:
                te_arr.append(np.mean(tracking_error[1 : idx_end + 1]))
            else:
                te_arr.append(np.mean(tracking_error[1:]))
    return np.array(fa_rel_arr).reshape((-1,)), np.array(te_arr).reshape((-1,))


def _benchmark_reference(pred, gt):
    """Transcript of DeepEvT's scripts/benchmark.py per-sequence numbers (without its time shift)."""
    inlier_ratio_arr, fa_rel_nz_arr = [], []
    for thresh in np.arange(1, 32, 1):
        fa_rel, _ = _deepevt_reference(pred, gt, False, thresh)
        inlier_ratio = np.sum(fa_rel > 0) / len(fa_rel)
        fa_rel_nz = fa_rel[np.nonzero(fa_rel)[0]] if inlier_ratio > 0 else [0]
        inlier_ratio_arr.append(inlier_ratio)
        fa_rel_nz_arr.append(np.mean(fa_rel_nz))
    fa_rel, te = _deepevt_reference(pred, gt, False, 5)
    if np.sum(fa_rel > 0) == 0:
        fa_rel, te = np.array([0.0]), [0]
    return {
        "DeepEvT_inlier_ratio": np.mean(inlier_ratio_arr),
        "DeepEvT_FA": np.mean(fa_rel_nz_arr),
        "DeepEvT_expected_FA": np.mean(np.array(inlier_ratio_arr) * np.array(fa_rel_nz_arr)),
        "DeepEvT_FA_5px": np.mean(fa_rel[np.nonzero(fa_rel)[0]]),
        "DeepEvT_TE_5px": np.mean(te),
    }


# --- 2D ---------------------------------------------------------------------------------------------------


def test_perfect_tracker_2d():
    gt = _gt_line(T11, n=3)
    m = metrics_2d(T11, gt, T11, gt.copy())
    for key in ("FA_2px", "FA_3px", "FA_5px", "TFR_2px", "TFR_3px", "TFR_5px"):
        assert m[key] == 1.0
    assert m["RMSE_2D"] == 0.0
    assert m["DeepEvT_FA_5px"] == m["DeepEvT_FA"] == m["DeepEvT_expected_FA"] == 1.0
    assert m["DeepEvT_inlier_ratio"] == 1.0
    assert m["DeepEvT_TE_5px"] == 0.0


def test_initial_sample_error_is_dropped():
    gt = _gt_line(T11)
    pred = gt.copy()
    pred[0, 0, 0] += 100.0  # the seed sample: DeepEvT discards err at GT sample 0
    m = metrics_2d(T11, gt, T11, pred)
    assert m["FA_2px"] == m["TFR_2px"] == 1.0
    assert m["RMSE_2D"] == 0.0


@pytest.mark.parametrize(
    ("t", "fa_2px", "fa_35px"),
    [
        # GT samples 1..10 have errors 1, 2, 1, 2.5, 1, 6, 6, 6, 6, 6 px; err[i] is at GT sample i+1.
        # 5 px: first err > 5 is err[5] (sample 6, t=6) -> idx_end = 5-1 = 4 -> fa = t[4]/t[10] = 4/10.
        #   (the last good sample is t=5, DeepEvT conservatively scores t=4.)
        # 2 px: first err > 2 is err[3] (sample 4) -> idx_end = 2 -> fa = t[2]/t[10] = 2/10.
        (T11, 0.2, 0.4),
        # Same samples, last GT time moved to 20 s: fa is time-based, 4/20 and 2/20.
        (np.r_[np.arange(10.0), 20.0], 0.1, 0.2),
    ],
)
def test_track_leaving_threshold(t, fa_2px, fa_35px):
    errors = [0.0, 1.0, 2.0, 1.0, 2.5, 1.0, 6.0, 6.0, 6.0, 6.0, 6.0]
    gt = _gt_line(t)
    pred = _offset_y(gt, [errors])
    m = metrics_2d(t, gt, t, pred)
    assert m["FA_2px"] == pytest.approx(fa_2px)
    assert m["FA_3px"] == pytest.approx(fa_35px)
    assert m["FA_5px"] == pytest.approx(fa_35px)
    assert m["TFR_2px"] == pytest.approx(4 / 10)  # 1, 2, 1, 1 are <= 2
    assert m["TFR_3px"] == m["TFR_5px"] == pytest.approx(5 / 10)
    assert m["RMSE_2D"] == pytest.approx(np.sqrt((1 + 4 + 1 + 6.25 + 1 + 5 * 36) / 10))
    # TE: mean of err[1 : idx_end + 1] = err[1:5] = 2, 1, 2.5, 1 (err[0] skipped too).
    assert m["DeepEvT_TE_5px"] == pytest.approx(6.5 / 4)
    assert m["DeepEvT_FA_5px"] == pytest.approx(fa_35px)

    fa_rel, te = compute_tracking_errors(rows_from_tracks(t, pred), rows_from_tracks(t, gt), 5)
    np.testing.assert_allclose(fa_rel, [fa_35px])
    np.testing.assert_allclose(te, [1.625])


def test_deepevt_threshold_sweep_by_hand():
    # One failing track (errors as above) and one perfect track; d = 1..31 px.
    # Failing track fa(d): d=1 -> 0 (err[1] = 2 > 1), d=2 -> 0.2, d=3..5 -> 0.4,
    # d=6..31 -> 1 (6 > 6 is False).
    errors = [0.0, 1.0, 2.0, 1.0, 2.5, 1.0, 6.0, 6.0, 6.0, 6.0, 6.0]
    gt = _gt_line(T11, n=2)
    m = metrics_2d(T11, gt, T11, _offset_y(gt, [errors, [0.0] * 11]))
    # inlier ratio: 1/2 at d=1, 1 elsewhere; FA over nonzero: 1, 0.6, 0.7 x3, 1 x26.
    assert m["DeepEvT_inlier_ratio"] == pytest.approx(30.5 / 31)
    assert m["DeepEvT_FA"] == pytest.approx((1 + 0.6 + 3 * 0.7 + 26) / 31)
    assert m["DeepEvT_expected_FA"] == pytest.approx((0.5 * 1 + 0.6 + 3 * 0.7 + 26) / 31)
    assert m["FA_2px"] == pytest.approx(0.6)
    assert m["FA_5px"] == m["DeepEvT_FA_5px"] == pytest.approx(0.7)


@pytest.mark.parametrize(
    ("first_bad", "fa_5px"),
    [
        (1, 0.0),  # err[0] (first sample after the seed) > 5 -> idx_end 0 -> FA 0
        (2, 0.0),  # err[1] > 5: "either of the first two samples" -> FA 0
        (3, 0.1),  # err[2] > 5 -> idx_end = 1 -> fa = t[1]/t[10]
    ],
)
def test_early_failure(first_bad, fa_5px):
    errors = [0.0] * 11
    errors[first_bad] = 9.0  # one bad GT sample only
    gt = _gt_line(T11)
    m = metrics_2d(T11, gt, T11, _offset_y(gt, [errors]))
    assert m["FA_5px"] == pytest.approx(fa_5px)
    assert m["TFR_5px"] == pytest.approx(9 / 10)


def test_paper_fa_counts_zero_age_tracks_deepevt_fa_does_not():
    # Tracks: fails at the first post-seed sample (fa 0), perfect (fa 1), fails at sample 6 (fa 0.4).
    gt = _gt_line(T11, n=3)
    errors = [[0.0] + [9.0] * 10, [0.0] * 11, [0.0] * 6 + [9.0] * 5]
    m = metrics_2d(T11, gt, T11, _offset_y(gt, errors))
    assert m["FA_5px"] == pytest.approx((0 + 1 + 0.4) / 3)
    assert m["DeepEvT_FA_5px"] == pytest.approx((1 + 0.4) / 2)
    assert m["TFR_5px"] == pytest.approx((0 + 1 + 0.5) / 3)
    assert m["RMSE_2D"] == pytest.approx(np.sqrt((10 * 81 + 5 * 81) / 30))


def test_interpolation_at_gt_times():
    # GT fixed at (0, 0), t = 0..4; predictions at half steps 0.5..4.5 with x = 0, 2, 0, 4, 0.
    # Linear interpolation at t = 1, 2, 3, 4: x = 1, 1, 2, 2 -> err[0..3] = 1, 1, 2, 2
    # (t = 0 is extrapolated to x = -1, error 1, and dropped as the seed sample).
    gt_t = np.arange(5.0)
    gt = np.zeros((5, 1, 2))
    pred_t = gt_t + 0.5
    pred = np.zeros((5, 1, 2))
    pred[:, 0, 0] = [0.0, 2.0, 0.0, 4.0, 0.0]
    m = metrics_2d(gt_t, gt, pred_t, pred, thresholds=(1.5, 2))
    assert m["FA_2px"] == m["TFR_2px"] == 1.0
    assert m["FA_1.5px"] == pytest.approx(1 / 4)  # err[2] > 1.5 -> idx_end 1 -> t[1]/t[4]
    assert m["TFR_1.5px"] == pytest.approx(2 / 4)
    assert m["RMSE_2D"] == pytest.approx(np.sqrt((1 + 1 + 4 + 4) / 4))


def test_gt_cropped_to_prediction_span_or_held_when_asynchronous():
    gt = _gt_line(T11)
    gt[10, 0, 0] += 50.0  # GT sample at t = 10, after the prediction ends at t = 9
    pred_rows = rows_from_tracks(T11[:10], gt[:10])
    gt_rows = rows_from_tracks(T11, gt)
    fa_rel, te = compute_tracking_errors(pred_rows, gt_rows, 5)
    np.testing.assert_allclose(fa_rel, [1.0])  # scored over t = 0..9 only
    np.testing.assert_allclose(te, [0.0])
    # asynchronous: the last prediction is held to t = 10, where GT is 51 px away -> err[9] > 5 -> t[8]/t[10].
    fa_rel, _ = compute_tracking_errors(pred_rows, gt_rows, 5, asynchronous=True)
    np.testing.assert_allclose(fa_rel, [0.8])


def test_visibility_mask_makes_samples_absent():
    # Track visible from t = 2; pred is garbage while hidden and at the seed t = 2, exact after,
    # then 9 px off from t = 8: err samples start at t = 3, first bad is t = 8 = err[5] -> idx_end 4 -> t = 6.
    gt = _gt_line(T11)
    gt[:2] = np.nan
    visible = np.ones((11, 1), dtype=bool)
    visible[:2] = False
    pred = _gt_line(T11)
    pred[:3, 0, 0] += 100.0
    pred[8:, 0, 1] += 9.0
    m = metrics_2d(T11, gt, T11, pred, gt_visible=visible)
    assert m["FA_5px"] == pytest.approx((6 - 2) / (10 - 2))
    assert m["TFR_5px"] == pytest.approx(5 / 8)


def test_port_matches_deepevt_transcript_and_benchmark_on_random_tracks():
    rng = np.random.default_rng(0)
    gt_t = np.arange(40) * 0.01
    gt = _gt_line(gt_t, n=12) + rng.normal(0, 1, (40, 12, 2))
    pred_t = np.arange(37) * 0.0105 + 0.002  # other times; ends before the GT, so GT gets cropped
    pred = rng.normal(0, 1, (37, 12, 2)).cumsum(axis=0) + _gt_line(pred_t, n=12)
    pred_rows, gt_rows = rows_from_tracks(pred_t, pred), rows_from_tracks(gt_t, gt)
    for thr in (1, 3, 5, 12):
        for asynchronous in (False, True):
            got = compute_tracking_errors(pred_rows, gt_rows, thr, asynchronous)
            want = _deepevt_reference(pred_rows, gt_rows, asynchronous, thr)
            np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(got[1], want[1], rtol=0, atol=1e-12)
    m = metrics_2d(gt_t, gt, pred_t, pred)
    assert m == metrics_2d_rows(pred_rows, gt_rows)
    for key, value in _benchmark_reference(pred_rows, gt_rows).items():
        assert m[key] == pytest.approx(value, abs=1e-12), key
    fa_rel, _ = compute_tracking_errors(pred_rows, gt_rows, 5)
    assert m["FA_5px"] == pytest.approx(np.mean(fa_rel), abs=1e-12)


def test_rows_round_trip():
    gt = _gt_line(T11, n=3)
    visible = np.ones((11, 3), dtype=bool)
    visible[4:, 1] = False
    rows = rows_from_tracks(T11, gt, visible)
    assert rows.shape == (33 - 7, 4)
    np.testing.assert_array_equal(rows[:3], [[0, 0, 10, 30], [1, 0, 10, 50], [2, 0, 10, 70]])
    t, xy, vis = tracks_from_rows(rows)
    np.testing.assert_array_equal(t, T11)
    np.testing.assert_array_equal(vis, visible)
    np.testing.assert_array_equal(xy[visible], gt[visible])
    assert np.isnan(xy[~visible]).all()


# --- 3D ---------------------------------------------------------------------------------------------------

# L2 errors of one track over T = 10 steps, in m (GT at the origin, error along x, so the norm is exact).
E_3D = [0.0, 0.05, 0.12, 0.3, 0.08, 0.18, 6.0, 0.10, 0.2, 0.05]


def _xyz_with_errors(errors_by_track: list[list[float]]) -> tuple[np.ndarray, np.ndarray]:
    errors = np.array(errors_by_track).T
    gt = np.zeros((*errors.shape, 3))
    pred = gt.copy()
    pred[:, :, 0] = errors
    return gt, pred


def test_perfect_tracker_3d():
    gt = np.random.default_rng(1).normal(0, 1, (20, 5, 3))
    m = metrics_3d(gt, gt.copy())
    for key in ("FA_0.10m", "FA_0.15m", "FA_0.20m", "TFR_0.10m", "TFR_0.15m", "TFR_0.20m"):
        assert m[key] == 1.0
    assert m["RMSE_3D"] == m["E3DTrack_RMSE"] == 0.0


def test_3d_metrics_on_constructed_errors():
    # E_3D track: 0.10 m -> first E > 0.10 at step 2 -> FA 2/10; within (<=): steps 0,1,4,7,9 -> 5/10.
    #             0.15 m -> first at step 3 -> 3/10; within: + step 2 -> 6/10.
    #             0.20 m -> first at step 3 -> 3/10; within: + steps 5, 8 -> 8/10.
    # Second track perfect: FA = TFR = 1.
    m = metrics_3d(*_xyz_with_errors([E_3D, [0.0] * 10]))
    assert m["FA_0.10m"] == pytest.approx((0.2 + 1) / 2)
    assert m["FA_0.15m"] == pytest.approx((0.3 + 1) / 2)
    assert m["FA_0.20m"] == pytest.approx((0.3 + 1) / 2)
    assert m["TFR_0.10m"] == pytest.approx((0.5 + 1) / 2)
    assert m["TFR_0.15m"] == pytest.approx((0.6 + 1) / 2)
    assert m["TFR_0.20m"] == pytest.approx((0.8 + 1) / 2)
    # E-3DTrack "rmse": the 6 m error is dropped, mean of the other 19 errors (sum 1.08).
    assert m["E3DTrack_RMSE"] == pytest.approx(1.08 / 19)
    squares = 0.05**2 + 0.12**2 + 0.3**2 + 0.08**2 + 0.18**2 + 36 + 0.1**2 + 0.2**2 + 0.05**2
    assert m["RMSE_3D"] == pytest.approx(np.sqrt(squares / 20))


def test_3d_first_step_quirk_of_e3dtrack():
    # Failing only at step 0: np.argwhere(...).any() is False -> counted as never failing (FA 1).
    only_first = [0.5] + [0.0] * 9
    # Failing at steps 0 and 2: the quirk does not apply -> first failure index 0 -> FA 0.
    first_and_third = [0.5, 0.0, 0.5] + [0.0] * 7
    m = metrics_3d(*_xyz_with_errors([only_first, first_and_third]))
    assert m["FA_0.10m"] == pytest.approx((1 + 0) / 2)
    assert m["TFR_0.10m"] == pytest.approx((0.9 + 0.8) / 2)


def test_e3dtrack_rmse_is_nan_when_every_error_is_dropped():
    m = metrics_3d(*_xyz_with_errors([[7.0] * 4]))
    assert np.isnan(m["E3DTrack_RMSE"])
    assert m["RMSE_3D"] == pytest.approx(7.0)


# --- averaging and errors ---------------------------------------------------------------------------------


def test_mean_over_sequences():
    got = mean_over_sequences([{"FA_5px": 0.2, "RMSE_2D": 4.0}, {"FA_5px": 0.6, "RMSE_2D": 1.0}])
    assert got == pytest.approx({"FA_5px": 0.4, "RMSE_2D": 2.5})
    with pytest.raises(MetricInputError, match="no per-sequence"):
        mean_over_sequences([])
    with pytest.raises(MetricInputError, match=r"results\[1\]"):
        mean_over_sequences([{"FA_5px": 0.2}, {"FA_2px": 0.2}])


def test_input_errors_2d():
    gt = _gt_line(T11, n=3)
    assert issubclass(MetricInputError, EtsimError) and issubclass(MetricInputError, ValueError)
    with pytest.raises(MetricInputError, match=r"gt_t: expected shape \(T,\)"):
        metrics_2d(np.array([]), gt[:0], T11, gt)
    with pytest.raises(MetricInputError, match=r"\(11, 2, 2\).*\(11, 3, 2\)"):
        metrics_2d(T11, gt, T11, gt[:, :2])
    with pytest.raises(MetricInputError, match=r"gt_xy: expected shape \(10, N>=1, 2\), got \(11, 3, 2\)"):
        metrics_2d(T11[:10], gt, T11, gt)
    with pytest.raises(MetricInputError, match="increase strictly"):
        metrics_2d(np.r_[T11[:5], T11[4:10]], gt, T11, gt)
    nan_gt = gt.copy()
    nan_gt[3, 1, 0] = np.nan
    with pytest.raises(MetricInputError, match="gt_xy: non-finite value at step 3, track 1"):
        metrics_2d(T11, nan_gt, T11, gt)
    with pytest.raises(MetricInputError, match=r"visible: expected a bool array of shape \(11, 3\)"):
        metrics_2d(T11, gt, T11, gt, gt_visible=np.ones((11, 2), dtype=bool))
    with pytest.raises(MetricInputError, match="two GT samples"):
        metrics_2d(T11, gt, 3.2 + 0.05 * T11, gt)  # GT outlasts the prediction, none inside its span
    with pytest.raises(MetricInputError, match=r"\(M>=1, 4\)"):
        compute_tracking_errors(np.zeros((0, 4)), rows_from_tracks(T11, gt), 5)


def test_input_errors_3d():
    gt, pred = _xyz_with_errors([E_3D, E_3D])
    with pytest.raises(MetricInputError, match=r"\(9, 2, 3\) and gt_xyz \(10, 2, 3\)"):
        metrics_3d(gt, pred[:9])
    with pytest.raises(MetricInputError, match=r"gt_xyz: expected shape \(T>=1, N>=1, 3\), got \(0, 2, 3\)"):
        metrics_3d(gt[:0], pred[:0])
    gt[4, 0, 2] = np.nan
    with pytest.raises(MetricInputError, match="gt_xyz: non-finite value at step 4, track 0"):
        metrics_3d(gt, pred)
