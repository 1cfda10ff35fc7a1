"""Event representations against hand-computed values and literal loop ports of DeepEvT / E-RAFT."""

from __future__ import annotations

import numpy as np
import pytest

from etsim.errors import ConfigError, EtsimError
from etsim.events.representations import (
    REPRESENTATIONS,
    accumulate_sbt_max,
    event_frame,
    event_frame_bgr,
    event_frame_gray,
    merge_sbt_max,
    polarity_count_stack,
    represent,
    sbt_max,
    voxel_grid,
)
from etsim.events.types import make_events

H, W = 3, 4
ON, OFF = True, False


def events_of(rows) -> np.ndarray:
    """Events from (x, y, t, p) rows."""
    x, y, t, p = zip(*rows, strict=True) if rows else ((), (), (), ())
    return make_events(np.array(x), np.array(y), np.array(t, dtype=np.int64), np.array(p, dtype=bool))


# Window [1000, 2000), 5 bins of 200 us: bin b = floor((t - 1000) / 200), channel 2b + p.
STEP = events_of(
    [
        (0, 2, 999, ON),  # before the window: ignored
        (0, 0, 1000, ON),  # bin 0, ch 1, value 0 (same as an empty cell)
        (1, 0, 1100, ON),  # bin 0, ch 1, value 0.1
        (1, 0, 1150, ON),  # same cell, later: value 0.15 wins
        (2, 1, 1199, OFF),  # bin 0, ch 0, value 0.199
        (2, 1, 1200, OFF),  # bin edge: bin 1, ch 2, value 0.2
        (3, 2, 1999, ON),  # bin 4, ch 9, value 0.999
        (3, 2, 2000, OFF),  # t1 itself: ignored
        (0, 1, 2500, ON),  # after the window: ignored
    ]
)


def test_sbt_max_hand_computed():
    # S[2b + p, y, x] = max (t - t0) / (t1 - t0) over the cell's events, 0 where none.
    expected = np.zeros((10, H, W), np.float32)
    expected[1, 0, 1] = 0.15
    expected[0, 1, 2] = 0.199
    expected[2, 1, 2] = 0.2
    expected[9, 2, 3] = 0.999
    out = sbt_max(STEP, 1000, 2000, H, W)
    assert out.shape == (10, H, W) and out.dtype == np.float32
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-7)


def test_count_stack_hand_computed():
    expected = np.zeros((10, H, W), np.float32)
    expected[1, 0, 0] = 1
    expected[1, 0, 1] = 2
    expected[0, 1, 2] = 1
    expected[2, 1, 2] = 1
    expected[9, 2, 3] = 1
    out = polarity_count_stack(STEP, 1000, 2000, H, W)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, expected)
    assert out[1::2].sum() == 4 and out[0::2].sum() == 2  # ON and OFF events inside the window


def test_voxel_grid_bin_centre_halfway_and_totals():
    # 5 bins over [0, 400): t_n = 4 t / 400 = t / 100.
    events = events_of(
        [
            (0, 0, 0, ON),  # t_n = 0: weight 1 in bin 0
            (1, 0, 100, OFF),  # t_n = 1 (a bin centre): weight 1 in bin 1
            (2, 1, 150, ON),  # t_n = 1.5: 0.5 in bin 1, 0.5 in bin 2
            (3, 2, 375, OFF),  # t_n = 3.75: 0.25 in bin 3, 0.75 in bin 4
            (3, 2, 400, ON),  # t1: ignored
        ]
    )
    expected = np.zeros((10, H, W), np.float32)
    expected[2 * 0 + 1, 0, 0] = 1.0
    expected[2 * 1 + 0, 0, 1] = 1.0
    expected[2 * 1 + 1, 1, 2] = 0.5
    expected[2 * 2 + 1, 1, 2] = 0.5
    expected[2 * 3 + 0, 2, 3] = 0.25
    expected[2 * 4 + 0, 2, 3] = 0.75
    out = voxel_grid(events, 0, 400, H, W)
    np.testing.assert_allclose(out, expected, atol=1e-7)
    assert out[1::2].sum() == pytest.approx(2) and out[0::2].sum() == pytest.approx(2)


def test_voxel_grid_one_bin_puts_all_weight_in_it():
    events = events_of([(0, 0, 10, ON), (1, 1, 50, OFF), (0, 0, 90, ON)])
    out = voxel_grid(events, 0, 100, H, W, bins=1)
    assert out.shape == (2, H, W)
    assert out[1, 0, 0] == 2 and out[0, 1, 1] == 1 and out.sum() == 3


def test_voxel_grid_normalize():
    # Non-zero entries 1, 0.5, 0.5: mean 2/3, unbiased std sqrt(1/12) -> 2/sqrt(3), -1/sqrt(3), -1/sqrt(3).
    events = events_of([(0, 0, 0, ON), (1, 1, 150, ON)])
    out = voxel_grid(events, 0, 400, H, W, normalize=True)
    assert out[1, 0, 0] == pytest.approx(2 / np.sqrt(3))
    assert out[3, 1, 1] == pytest.approx(-1 / np.sqrt(3)) and out[5, 1, 1] == pytest.approx(-1 / np.sqrt(3))
    assert np.count_nonzero(out) == 3
    # One non-zero entry: std undefined, only the mean is subtracted; no events: all zeros.
    assert not voxel_grid(events_of([(0, 0, 0, ON)]), 0, 400, H, W, normalize=True).any()
    assert not voxel_grid(events_of([]), 0, 400, H, W, normalize=True).any()


@pytest.mark.parametrize("name", sorted(REPRESENTATIONS))
def test_channel_layout_is_2b_plus_p(name):
    # One event per (bin, polarity), each at its own pixel, mid-bin: its channel must be 2b + p.
    bins, width, bin_us = 3, 6, 100
    rows = [(2 * b + p, 0, b * bin_us + 50, bool(p)) for b in range(bins) for p in (0, 1)]
    out = represent(name, events_of(rows), 0, bins * bin_us, 1, width, bins=bins)
    assert out.shape == (2 * bins, 1, width)
    for b in range(bins):
        for p in (0, 1):
            channels = np.flatnonzero(out[:, 0, 2 * b + p])
            assert 2 * b + p in channels
            if name != "voxel":  # the voxel grid also spreads weight to the neighbouring bin
                assert channels.tolist() == [2 * b + p]


def deepevt_time_surface_loop(events, t0, t1, height, width, bins):
    """Literal port of prepare_ec_subseq.py's time-surface loop (times in us), returned as (C, H, W)."""
    ts = np.zeros((height, width, 2 * bins))
    dt, dt_bin = t1 - t0, (t1 - t0) / bins
    for i_bin in range(bins):
        t0_bin = t0 + i_bin * dt_bin
        t1_bin = t0_bin + dt_bin
        for e in events[(events["t"] >= t0_bin) & (events["t"] < t1_bin)]:
            ts[e["y"], e["x"], 2 * i_bin + int(e["p"])] = e["t"] - t0
    return np.transpose(ts / dt, (2, 0, 1))


def eraft_voxel_loop(events, t0, t1, height, width, bins):
    """Per-event port of E-RAFT's temporal weights, one grid per polarity, window-normalised t."""
    grid = np.zeros((2 * bins, height, width))
    for e in events[(events["t"] >= t0) & (events["t"] < t1)]:
        t_n = (bins - 1) * (e["t"] - t0) / (t1 - t0)
        for b in (int(t_n), int(t_n) + 1):
            if b < bins:
                grid[2 * b + int(e["p"]), e["y"], e["x"]] += 1 - abs(b - t_n)
    return grid


def random_events(n, t_max, seed=0):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.integers(0, t_max, n))
    return make_events(rng.integers(0, W, n), rng.integers(0, H, n), t, rng.random(n) < 0.5)


def test_sbt_max_and_voxel_match_reference_loops():
    events = random_events(300, 3000)
    t0, t1 = 500, 2500  # window length divisible by the bins: the float bin edges of the loop are exact
    np.testing.assert_allclose(
        sbt_max(events, t0, t1, H, W), deepevt_time_surface_loop(events, t0, t1, H, W, 5), atol=1e-7
    )
    np.testing.assert_allclose(
        voxel_grid(events, t0, t1, H, W), eraft_voxel_loop(events, t0, t1, H, W, 5), atol=1e-6
    )
    inside = ((events["t"] >= t0) & (events["t"] < t1)).sum()
    assert polarity_count_stack(events, t0, t1, H, W).sum() == inside


@pytest.mark.parametrize("s", [2, 3])
def test_merged_sbt_max_is_the_sbt_max_of_the_whole_span(s):
    """s windows of 1000 us merged = sbt_max over their span, but for events at an inner window's start."""
    events = random_events(400, 1000 * s, seed=s)
    events = events[events["t"] % 1000 != 0]  # an event at a window's start is stored as 0 (empty)
    parts = np.stack([sbt_max(events, 1000 * i, 1000 * (i + 1), H, W) for i in range(s)])
    merged = merge_sbt_max(parts)
    np.testing.assert_allclose(merged, sbt_max(events, 0, 1000 * s, H, W), rtol=0, atol=1e-6)
    assert (merged > 0).sum() < (parts > 0).sum()  # a cell keeps one event of the s it may have had


def test_windows_accumulated_in_any_order_are_the_sbt_max_of_the_whole_span():
    """accumulate_sbt_max window by window (out of order) = sbt_max over the span, and the same bits
    whatever the order."""
    s = 4
    events = random_events(500, 1000 * s, seed=7)
    events = events[events["t"] % 1000 != 0]
    parts = [sbt_max(events, 1000 * i, 1000 * (i + 1), H, W) for i in range(s)]
    shuffled, ordered = np.zeros_like(parts[0]), np.zeros_like(parts[0])
    for i in (2, 0, 3, 1):
        accumulate_sbt_max(shuffled, parts[i], i, s)
    for i in range(s):
        accumulate_sbt_max(ordered, parts[i], i, s)
    np.testing.assert_allclose(shuffled, sbt_max(events, 0, 1000 * s, H, W), rtol=0, atol=1e-6)
    np.testing.assert_array_equal(shuffled, ordered)
    with pytest.raises(EtsimError, match=r"window index must be in \[0, 4\), got 4"):
        accumulate_sbt_max(ordered, parts[0], 4, s)
    with pytest.raises(EtsimError, match=r"out must be a C-contiguous float32 array of the window's shape"):
        accumulate_sbt_max(ordered[:, :-1], parts[0], 0, s)


def test_empty_window_gives_zeros():
    for name in REPRESENTATIONS:
        out = represent(name, STEP, 3000, 4000, H, W)
        assert out.shape == (10, H, W) and out.dtype == np.float32 and not out.any()


def test_event_frame_signed_count():
    events = events_of(
        [(0, 0, 1, ON), (0, 0, 2, ON), (0, 0, 3, OFF), (0, 0, 4, ON), (2, 1, 5, OFF), (2, 1, 6, OFF)]
    )
    expected = np.zeros((H, W), np.int32)
    expected[0, 0] = 2
    expected[1, 2] = -2
    out = event_frame(events, H, W)
    assert out.dtype == np.int32
    np.testing.assert_array_equal(out, expected)


def test_event_frame_gray():
    rows = [(0, 0, 1, ON)] * 9 + [(1, 0, 2, OFF)] * 4 + [(2, 0, 3, ON), (2, 0, 4, OFF)] + [(3, 0, 5, ON)]
    events = events_of(sorted(rows, key=lambda r: r[2]))
    out = event_frame_gray(events, H, W, clip=4)
    assert out.dtype == np.uint8
    assert out[0].tolist() == [255, 1, 128, 128 + round(127 / 4)]  # clipped ON, full OFF, cancelled, +1
    assert (out[1:] == 128).all()  # no events
    assert event_frame_gray(events, H, W, clip=1)[0].tolist() == [255, 1, 128, 255]


def test_event_frame_bgr():
    events = events_of(
        [(0, 0, 1, ON), (1, 0, 2, OFF), (2, 0, 3, ON), (2, 0, 4, OFF), (3, 0, 5, ON), (3, 0, 6, ON)]
    )
    out = event_frame_bgr(events, H, W)
    assert out.shape == (H, W, 3) and out.dtype == np.uint8
    blue, red = [255, 0, 0], [0, 0, 255]
    assert out[0].tolist() == [blue, red, red, blue]  # an ON/OFF tie is red, as in E-RAFT
    assert (out[1:] == 255).all()  # white where no events


def test_errors():
    with pytest.raises(EtsimError, match="t1 > t0"):
        sbt_max(STEP, 2000, 2000, H, W)
    with pytest.raises(EtsimError, match="bins"):
        voxel_grid(STEP, 1000, 2000, H, W, bins=0)
    with pytest.raises(EtsimError, match="integers"):
        polarity_count_stack(STEP, 1000.5, 2000, H, W)
    with pytest.raises(EtsimError, match="EVENT_DTYPE"):
        sbt_max(np.zeros(3, dtype=[("x", "i4"), ("y", "i4"), ("t", "i8"), ("p", "?")]), 0, 10, H, W)
    with pytest.raises(EtsimError, match="EVENT_DTYPE"):
        event_frame(np.zeros((3, 4)), H, W)
    with pytest.raises(EtsimError, match="sorted"):
        sbt_max(events_of([(0, 0, 5, ON), (0, 0, 4, ON)]), 0, 10, H, W)
    with pytest.raises(EtsimError, match="x=4"):
        sbt_max(events_of([(4, 0, 5, ON)]), 0, 10, H, W)
    with pytest.raises(EtsimError, match="y=-1"):
        event_frame(events_of([(0, -1, 5, ON)]), H, W)
    with pytest.raises(EtsimError, match="clip"):
        event_frame_gray(STEP, H, W, clip=0)
    with pytest.raises(ConfigError, match="sbt_max, count, voxel"):
        represent("sbt", STEP, 1000, 2000, H, W)


def test_out_of_image_event_outside_window_is_ignored():
    events = events_of([(9, 9, 5, ON), (1, 1, 20, ON)])
    assert polarity_count_stack(events, 10, 30, H, W).sum() == 1
