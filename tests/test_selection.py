"""Algorithm 1 (sequence selection) against hand-worked cases: which windows, which points, which errors."""

from __future__ import annotations

import numpy as np
import pytest

from etsim.config import validate
from etsim.data.selection import (
    SelectionConfig,
    cap_points,
    select_from_tracks,
    select_sequences,
    window_points,
)
from etsim.errors import ConfigError

CFG = SelectionConfig()


def tracks(n_frames: int, steps_px: list[float], depth: float = 5.0):
    """Points moving along x at the given px/frame, one row of y per point, all visible at ``depth``."""
    t = np.arange(n_frames, dtype=np.float64)[:, None]
    x = t * np.asarray(steps_px, dtype=np.float64)[None, :]
    y = np.broadcast_to(10.0 * np.arange(len(steps_px), dtype=np.float64), x.shape)
    trajs = np.stack([x, y], axis=-1)
    return trajs, np.ones(x.shape, dtype=bool), np.full(x.shape, depth)


def windows(seqs) -> list[tuple[int, int]]:
    return [(s.start, s.length) for s in seqs]


def test_defaults_are_the_papers_values():
    assert CFG.lengths == (30, 24, 16, 12)
    assert (CFG.max_points, CFG.min_points, CFG.max_step_px) == (30, 1, 12.0)
    assert CFG.mean_step_px == (2.0, 12.0) and CFG.depth_m == (0.9, 50.0)


def test_forty_frames_give_one_window():
    # s=0: [0,30) valid -> accepted; s=1..29 inside it; s=30: 10 frames left, even 12 does not fit.
    seqs = select_from_tracks(*tracks(40, [5.0]), CFG)
    assert windows(seqs) == [(0, 30)]
    np.testing.assert_array_equal(seqs[0].points, [0])
    assert seqs[0].points.dtype == np.int64


@pytest.mark.parametrize(
    ("n_frames", "expected"),
    [
        # 70: (0,30), (30,30); s=60 has 10 frames left -> nothing.
        (70, [(0, 30), (30, 30)]),
        # 82: (0,30), (30,30); s=60 has 22 left: 30 and 24 do not fit, 16 does -> (60,16); s=76: 6 left.
        (82, [(0, 30), (30, 30), (60, 16)]),
        # 84: s=60 has 24 left -> (60,24) exactly to the end.
        (84, [(0, 30), (30, 30), (60, 24)]),
        # 11 frames: no length fits at all.
        (11, []),
        # 12 frames: only the shortest length fits.
        (12, [(0, 12)]),
    ],
)
def test_greedy_longest_first(n_frames, expected):
    assert windows(select_from_tracks(*tracks(n_frames, [5.0]), CFG)) == expected


def test_invisible_from_frame_20_on():
    # Visible on [0,20) only. s=0: 30 and 24 include frame 20, 16 does not -> (0,16). Every window that
    # starts at s >= 16 includes frame 20 or later: nothing more.
    trajs, vis, depth = tracks(60, [5.0])
    vis[20:] = False
    assert windows(select_from_tracks(trajs, vis, depth, CFG)) == [(0, 16)]


def test_occluded_at_frame_20_only():
    # s=0 -> (0,16) as above. s=16..20: every window [s, s+l) with l >= 12 contains frame 20 -> rejected.
    # s=21: [21,51) fits in 60 frames and is visible -> (21,30). s=51: 9 frames left.
    trajs, vis, depth = tracks(60, [5.0])
    vis[20] = False
    assert windows(select_from_tracks(trajs, vis, depth, CFG)) == [(0, 16), (21, 30)]


def test_too_slow_point_is_dropped():
    # Point 1 moves 1 px/frame < 2 px mean: dropped; point 0 carries the window.
    seqs = select_from_tracks(*tracks(30, [5.0, 1.0]), CFG)
    assert windows(seqs) == [(0, 30)]
    np.testing.assert_array_equal(seqs[0].points, [0])
    assert select_from_tracks(*tracks(30, [1.0]), CFG) == []


def test_mean_step_bounds_are_inclusive_and_configurable():
    trajs, vis, depth = tracks(12, [2.0, 12.0, 1.5, 10.0])
    np.testing.assert_array_equal(window_points(trajs, vis, depth, CFG), [0, 1, 3])
    # With hi = 8 px the 10 px/frame point fails on the mean although its max step is within 12 px.
    cfg = SelectionConfig(mean_step_px=(2.0, 8.0))
    np.testing.assert_array_equal(window_points(trajs, vis, depth, cfg), [0])


def test_one_jump_of_13px_drops_windows_containing_it():
    # X[10] - X[9] = 13 px, 5 px elsewhere (mean stays < 12, so the max-step test is what rejects).
    # Any window with s <= 9 and s + l >= 11 contains that step: all windows from s = 0..9 (l >= 12).
    # s=10: [10,40) -> accepted.
    trajs, vis, depth = tracks(40, [5.0])
    trajs[10:, 0, 0] += 8.0
    assert windows(select_from_tracks(trajs, vis, depth, CFG)) == [(10, 30)]


def test_jump_point_dropped_only_from_windows_with_the_jump():
    # Point 0 jumps between frames 9 and 10, point 1 is always good: [0,30) keeps only point 1,
    # [30,60) keeps both.
    trajs, vis, depth = tracks(60, [5.0, 5.0])
    trajs[10:, 0, 0] += 8.0
    seqs = select_from_tracks(trajs, vis, depth, CFG)
    assert windows(seqs) == [(0, 30), (30, 30)]
    np.testing.assert_array_equal(seqs[0].points, [1])
    np.testing.assert_array_equal(seqs[1].points, [0, 1])


def test_depth_validity():
    # Points: 0 good, 1 has 0.5 m at one frame, 2 NaN, 3 60 m, 4 +inf, 5 exactly 0.9 m, 6 exactly 50 m.
    trajs, vis, depth = tracks(12, [5.0] * 7)
    depth[3, 1], depth[3, 2], depth[3, 3], depth[3, 4] = 0.5, np.nan, 60.0, np.inf
    depth[:, 5], depth[:, 6] = 0.9, 50.0
    np.testing.assert_array_equal(window_points(trajs, vis, depth, CFG), [0, 5, 6])


def test_nan_positions_are_invalid_not_a_crash():
    trajs, vis, depth = tracks(30, [5.0, 5.0, 5.0])
    trajs[5, 0, 0] = np.nan
    trajs[:, 2] = np.nan
    seqs = select_from_tracks(trajs, vis, depth, CFG)
    assert windows(seqs) == [(0, 30)]
    np.testing.assert_array_equal(seqs[0].points, [1])


def test_no_points_at_all():
    trajs, vis, depth = np.zeros((40, 0, 2)), np.zeros((40, 0), bool), np.zeros((40, 0))
    assert select_from_tracks(trajs, vis, depth, CFG) == []


def test_cap_points_farthest_point_sampling_by_hand():
    # First-frame x positions of ids 0..5 (y = 0). Seed: id 0 (x=0).
    # Distances to {0}: [0,1,10,5,9,2] -> id 2. To {0,2}: id1 1, id3 5, id4 1, id5 2 -> id 3.
    # To {0,2,3}: id1 1, id4 1, id5 2 -> id 5. To {0,2,3,5}: id1 1, id4 1 -> tie, lowest id: 1.
    x = np.array([0.0, 1.0, 10.0, 5.0, 9.0, 2.0])
    window = np.zeros((12, 6, 2))
    window[:, :, 0] = x
    ids = np.arange(6)
    np.testing.assert_array_equal(cap_points(window, ids, 3), [0, 2, 3])
    np.testing.assert_array_equal(cap_points(window, ids, 4), [0, 2, 3, 5])
    np.testing.assert_array_equal(cap_points(window, ids, 5), [0, 1, 2, 3, 5])
    np.testing.assert_array_equal(cap_points(window, ids, 6), ids)
    # Seeded from the lowest *valid* id: 1 (x=1), farthest from it is id 2 (x=10). Input order is irrelevant.
    np.testing.assert_array_equal(cap_points(window, [5, 3, 1, 2, 4], 2), [1, 2])


def test_cap_points_with_coincident_points_still_keeps_max_points():
    # ids 0, 1, 2 share x=0, id 3 at x=5: picks 0, then 3; the rest are at distance 0 from a pick, and the
    # lowest not yet picked (1) comes next, never a repeat of 0.
    window = np.zeros((12, 4, 2))
    window[:, 3, 0] = 5.0
    np.testing.assert_array_equal(cap_points(window, np.arange(4), 3), [0, 1, 3])


def test_more_than_max_points_are_capped_deterministically():
    # 40 valid points on a line, spaced unevenly in y; the cap keeps exactly 30, the same each time, and the
    # kept set is what cap_points picks on the accepted window's first frame.
    rng = np.random.default_rng(0)
    trajs, vis, depth = tracks(30, [5.0] * 40)
    trajs[:, :, 1] = rng.uniform(0, 300, size=40)[None, :]
    first = select_from_tracks(trajs, vis, depth, CFG)
    second = select_from_tracks(trajs, vis, depth, CFG)
    assert windows(first) == [(0, 30)]
    assert len(first[0].points) == 30
    np.testing.assert_array_equal(first[0].points, second[0].points)
    assert np.all(np.diff(first[0].points) > 0)
    np.testing.assert_array_equal(first[0].points, cap_points(trajs, np.arange(40), 30))


def test_min_points():
    data = tracks(30, [5.0, 5.0, 5.0])
    assert select_from_tracks(*data, SelectionConfig(min_points=4)) == []
    assert windows(select_from_tracks(*data, SelectionConfig(min_points=3))) == [(0, 30)]


def test_custom_lengths():
    # lengths (10, 5), 23 frames: (0,10), (10,10), s=20 has 3 frames left < 5.
    assert windows(select_from_tracks(*tracks(23, [5.0]), SelectionConfig(lengths=(10, 5)))) == [
        (0, 10),
        (10, 10),
    ]


def test_per_start_window_callback():
    # Candidates at s < 5 are all too slow: every fitting length is tried and rejected. At s=5 three good
    # points -> (5,30). s=6..34 lie inside it and are never asked for. s=35 (15 frames left): 30, 24, 16 do
    # not fit, 12 does; its candidates are one slow and one good point -> (35,12) with point 1.
    # s=36..46 inside; s=47: 3 frames left.
    calls = []

    def window(s, length):
        calls.append((s, length))
        steps = [1.0, 1.0] if s < 5 else [5.0, 5.0, 5.0] if s < 35 else [1.0, 5.0]
        return tracks(length, steps)

    seqs = select_sequences(50, window, CFG)
    assert windows(seqs) == [(5, 30), (35, 12)]
    np.testing.assert_array_equal(seqs[0].points, [0, 1, 2])
    np.testing.assert_array_equal(seqs[1].points, [1])
    assert calls == [(s, n) for s in range(5) for n in CFG.lengths] + [(5, 30), (35, 12)]


def test_window_of_wrong_length_is_an_error():
    with pytest.raises(ValueError, match="expected 30"):
        select_sequences(40, lambda s, n: tracks(n - 1, [5.0]), CFG)


def test_mismatched_track_shapes_are_an_error():
    trajs, vis, depth = tracks(30, [5.0])
    with pytest.raises(ValueError, match="expected trajs_2d"):
        select_from_tracks(trajs, vis[:, :0], depth, CFG)


def test_config_from_plain_data():
    cfg = validate(SelectionConfig, {"lengths": [20, 10], "depth_m": [1, 20]}, "test")
    assert cfg.lengths == (20, 10) and cfg.depth_m == (1.0, 20.0)


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"lengths": [12, 16]}, "lengths"),
        ({"lengths": [30, 30]}, "lengths"),
        ({"lengths": [30, 1]}, "lengths"),
        ({"lengths": []}, "lengths"),
        ({"mean_step_px": [12, 2]}, "mean_step_px"),
        ({"depth_m": [50, 0.9]}, "depth_m"),
        ({"depth_m": [-1, 5]}, "depth_m"),
        ({"max_points": 0}, "max_points"),
        ({"min_points": 31}, "min_points"),
        ({"max_step_px": 0}, "max_step_px"),
        ({"max_pointz": 3}, "max_pointz"),
    ],
)
def test_config_errors_name_the_field(data, field):
    with pytest.raises(ConfigError, match=field):
        validate(SelectionConfig, data, "test")
