"""First-sight feature errors against hand-built tracks: exact tracks give 0, a known pixel offset shows."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from etsim.errors import EtsimError
from etsim.geometry import invert_pose, make_pose, transform_points
from etsim.vo.track_error import error_walk_px, first_sight_errors_px, first_sight_offsets_px, median_per_step

K = np.array([[225.0, 0, 172.5], [0, 225.0, 129.5], [0, 0, 1]])


def _episode(steps=20, n=6, seed=0):
    """A camera moving and turning past static world points; the exact camera-frame points per step."""
    rng = np.random.default_rng(seed)
    X = rng.uniform([-1, -1, 3], [1, 1, 5], (n, 3))
    poses = np.stack(
        [
            make_pose(Rotation.from_euler("y", 0.5 * k, degrees=True).as_matrix(), [0.02 * k, 0, 0])
            for k in range(steps)
        ]
    )
    points = np.stack([transform_points(invert_pose(T), X) for T in poses])
    ids = np.tile(np.arange(10, 10 + n), (steps, 1))
    return ids, points, np.ones((steps, n), bool), poses


def test_exact_tracks_have_no_error_and_a_pixel_offset_is_measured():
    ids, points, valid, poses = _episode()
    steps, errors = first_sight_errors_px(ids, points, valid, poses, K)
    assert errors.shape == (19 * 6,)
    np.testing.assert_array_equal(steps, np.repeat(np.arange(1, 20), 6))
    np.testing.assert_allclose(errors, 0, atol=1e-9)
    # feature 0 drifts 3 px right from step 5 on: shift its point by 3 px at its own depth
    moved = points.copy()
    moved[5:, 0, 0] += 3.0 * moved[5:, 0, 2] / K[0, 0]
    steps, errors = first_sight_errors_px(ids, moved, valid, poses, K)
    np.testing.assert_allclose(errors.reshape(19, 6)[4:, 0], 3.0, atol=1e-9)
    np.testing.assert_allclose(errors.reshape(19, 6)[:, 1:], 0, atol=1e-9)
    # per step: median of 6 (one at 3 px) is 0; with features 0-3 all moved, the median is 3
    moved[5:, :4, 0] += 3.0 * moved[5:, :4, 2] / K[0, 0] - (moved[5:, :4, 0] - points[5:, :4, 0])
    per_step = median_per_step(*first_sight_errors_px(ids, moved, valid, poses, K), 20)
    assert np.isnan(per_step[0])
    np.testing.assert_allclose(per_step[1:5], 0, atol=1e-9)
    np.testing.assert_allclose(per_step[5:], 3.0, atol=1e-9)


def test_invalid_slots_and_new_ids_start_no_error():
    ids, points, valid, poses = _episode()
    valid[:8, 2] = False  # feature 2 is first sent at step 8, where its point is wrong by 1 m
    points[8, 2] += 1.0
    points[:8, 2] = np.nan  # invalid slots may hold anything
    _, errors = first_sight_errors_px(ids, points, valid, poses, K)
    assert np.isfinite(errors).all()
    assert errors.max() > 10  # feature 2's wrong first sight: later exact points disagree with it
    ids[10:, 3] = 99  # renamed from step 10: a new feature, no error at its first sight
    assert first_sight_errors_px(ids, points, valid, poses, K)[1].size == errors.size - 1


def test_shapes_are_checked():
    ids, points, valid, poses = _episode()
    with pytest.raises(EtsimError, match="first_sight_offsets_px: need ids"):
        first_sight_errors_px(ids, points[:, :3], valid, poses, K)


def test_the_error_walk_is_the_rms_change_over_the_lag_with_the_first_sight_at_zero():
    ids, points, valid, poses = _episode()
    offsets_of = lambda moved: first_sight_offsets_px(ids, moved, valid, poses, K)  # noqa: E731
    steps, seen_ids, offsets = offsets_of(points)
    assert steps.shape == seen_ids.shape == (20 * 6,) and offsets.shape == (20 * 6, 2)
    assert error_walk_px(steps, seen_ids, offsets, 4) == pytest.approx(0, abs=1e-9)
    # feature 0 walks +1 px in x at every step (its error at step k: k px); the rest stay exact
    moved = points.copy()
    moved[:, 0, 0] += np.arange(20) * moved[:, 0, 2] / K[0, 0]
    steps, seen_ids, offsets = offsets_of(moved)
    np.testing.assert_allclose(offsets[seen_ids == 10], np.c_[np.arange(20), np.zeros(20)], atol=1e-9)
    # 16 pairs 4 steps apart per feature, 6 features: feature 0's 16 changes are 4 px in x, 0 in y
    expected = np.sqrt(16 * 4.0**2 / (6 * 16 * 2))
    assert error_walk_px(steps, seen_ids, offsets, 4) == pytest.approx(expected, rel=1e-9)
    valid[:, 1:] = False  # only feature 0 left: every pair changes by the lag in x
    steps, seen_ids, offsets = first_sight_offsets_px(ids, moved, valid, poses, K)
    assert error_walk_px(steps, seen_ids, offsets, 7) == pytest.approx(7 / np.sqrt(2), rel=1e-9)
    assert np.isnan(error_walk_px(steps, seen_ids, offsets, 20))  # no id seen 20 steps apart
    with pytest.raises(EtsimError, match="lag must be >= 1"):
        error_walk_px(steps, seen_ids, offsets, 0)
