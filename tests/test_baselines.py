"""Baseline trackers against the known motion, depth and disparity of synthetic event streams."""

from __future__ import annotations

import numpy as np
import pytest

from etsim.errors import EtsimError
from etsim.eval.baselines import (
    BASELINES,
    KLT,
    ConstantVelocity,
    ZeroMotion,
    with_depth_lookup,
    with_stereo_matching,
)
from etsim.eval.trackers import Sensor, TrackStep, run_tracker
from etsim.events.types import EVENT_DTYPE, make_events
from etsim.geometry import project

H, W = 72, 96
K = np.array([[100.0, 0.0, (W - 1) / 2], [0.0, 100.0, (H - 1) / 2], [0.0, 0.0, 1.0]])
DT_US = 4167  # one 240 Hz tracking step
STEPS = 11  # t_0 .. t_10
VELOCITY = np.array([1.0, 0.5])  # px per step
REF = np.zeros((H, W), np.float32)  # the baselines never look at the reference frame


class Blobs:
    """Test fixture: random Gaussian blobs on a dim background, rendered exactly at any subpixel shift."""

    def __init__(self, seed: int = 0, n: int = 40) -> None:
        rng = np.random.default_rng(seed)
        self.cx, self.cy = rng.uniform(20, W - 20, n), rng.uniform(15, H - 15, n)
        self.sigma, self.amp = rng.uniform(2, 4, n), rng.uniform(0.3, 1.0, n)
        self.yy, self.xx = np.mgrid[0:H, 0:W].astype(np.float64)

    def image(self, shift: np.ndarray) -> np.ndarray:
        dx = self.xx[None] - (self.cx + shift[0])[:, None, None]
        dy = self.yy[None] - (self.cy + shift[1])[:, None, None]
        g = np.exp(-(dx**2 + dy**2) / (2 * self.sigma[:, None, None] ** 2))
        return 0.2 + np.einsum("m,mhw->hw", self.amp, g)


def events_between(before: np.ndarray, after: np.ndarray, t: int, threshold: float = 0.05) -> np.ndarray:
    """Test fixture, not the pixel model: floor(|Δ log I| / threshold) events (<= 4) per pixel at ``t``."""
    change = np.log(after) - np.log(before)
    counts = np.minimum(np.floor(np.abs(change) / threshold), 4).astype(np.int64).ravel()
    idx = np.repeat(np.arange(H * W), counts)
    return make_events(idx % W, idx // W, np.full(idx.size, t, np.int64), change.ravel()[idx] > 0)


def stream(blobs: Blobs, offset_x: float = 0.0) -> tuple[np.ndarray, list[np.ndarray]]:
    """Timestamps (s) and per-step events: the blobs move by VELOCITY per step, shifted by ``offset_x``.

    ``events[k]`` is the window ``[t_{k-1}, t_k)``, ``t_k = (k + 1) DT_US``: the blobs at ``k - 1`` vs ``k``.
    """
    shift = np.array([offset_x, 0.0])
    frames = [blobs.image(shift + VELOCITY * k) for k in range(-1, STEPS)]
    events = [events_between(frames[k], frames[k + 1], (k + 1) * DT_US - DT_US // 2) for k in range(STEPS)]
    return (np.arange(STEPS) + 1) * DT_US / 1e6, events


@pytest.fixture(scope="module")
def scene():
    blobs = Blobs()
    timestamps, events = stream(blobs)
    queries = np.stack([blobs.cx[:10], blobs.cy[:10]], axis=1)
    return blobs, timestamps, events, queries


SENSOR = Sensor(K, W, H)
PIXELS = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))


def test_zero_motion_returns_the_queries(scene):
    _, timestamps, events, queries = scene
    out = run_tracker(ZeroMotion(), queries, REF, timestamps, events, SENSOR)
    assert out["xy"].shape == (STEPS, len(queries), 2) and set(out) == {"xy", "confidence"}
    np.testing.assert_array_equal(out["xy"], np.broadcast_to(queries, out["xy"].shape))
    np.testing.assert_array_equal(out["confidence"], 1.0)


def test_klt_tracks_the_translation(scene):
    _, timestamps, events, queries = scene
    original = queries.copy()
    out = run_tracker(KLT(), queries, REF, timestamps, events, SENSOR)
    truth = queries[None] + VELOCITY * np.arange(STEPS)[:, None, None]
    np.testing.assert_array_equal(queries, original)  # the caller's queries are not touched
    assert np.abs(out["xy"] - truth).max() < 1.0
    assert np.all(out["confidence"][1:] > 0.5) and np.all(out["confidence"] <= 1)


def test_klt_loses_points_without_events_and_keeps_them_still(scene):
    _, timestamps, events, queries = scene
    empty = np.empty(0, EVENT_DTYPE)
    corner = np.array([[3.0, 3.0]])  # far from every blob: no events near it
    out = run_tracker(KLT(), np.vstack([queries[:1], corner]), REF, timestamps, events, SENSOR)
    assert np.all(out["confidence"][1:, 1] == 0) and np.all(out["confidence"][1:, 0] > 0.5)
    np.testing.assert_array_equal(out["xy"][:, 1], np.broadcast_to(corner[0], (STEPS, 2)))
    # A step without any event loses every point, which then stays where it was.
    klt = KLT()
    klt.init(queries, REF, timestamps[0], SENSOR, events=events[0])
    first = klt.step(events[1], timestamps[1])
    after = klt.step(empty, timestamps[2])
    later = klt.step(events[3], timestamps[3])
    np.testing.assert_array_equal(after.xy, first.xy)
    np.testing.assert_array_equal(later.xy, first.xy)
    assert np.all(later.confidence == 0)


def test_without_events_before_t0_the_points_hold_until_the_first_frame(scene):
    """A sequence that starts where the recording does: no frame at t0, LK starts from the first step's."""
    _, timestamps, events, queries = scene
    late = [np.empty(0, EVENT_DTYPE), *events[1:]]
    truth = queries[None] + VELOCITY * np.arange(STEPS)[:, None, None]
    out = run_tracker(KLT(), queries, REF, timestamps, late, SENSOR)
    np.testing.assert_array_equal(out["xy"][1], queries)  # nothing to track from yet: held
    assert np.abs(out["xy"][1:] - (truth[1:] - VELOCITY)).max() < 1.0  # then one step behind the truth
    assert np.all(out["confidence"][2:] > 0.5)
    cv = run_tracker(ConstantVelocity(), queries, REF, timestamps, late, SENSOR)
    assert np.abs(cv["xy"][-1] - truth[-1]).max() < 1.5  # measured between the first two frames


def test_constant_velocity_extrapolates_the_first_klt_measurement(scene):
    _, timestamps, events, queries = scene
    klt = run_tracker(KLT(), queries, REF, timestamps, events, SENSOR)
    cv = run_tracker(ConstantVelocity(), queries, REF, timestamps, events, SENSOR)
    per_step = klt["xy"][1] - queries  # equal steps: the velocity times the step length
    np.testing.assert_allclose(
        cv["xy"], queries[None] + per_step * np.arange(STEPS)[:, None, None], atol=1e-9
    )
    np.testing.assert_array_equal(
        cv["confidence"][1:], np.broadcast_to(klt["confidence"][1], (STEPS - 1, 10))
    )
    assert np.abs(cv["xy"][-1] - (queries + VELOCITY * (STEPS - 1))).max() < 1.5


def test_depth_lookup_is_bilinear_and_back_projects():
    sensor = Sensor(K, 4, 3)
    depth = np.array([[1.0, 2.0, 3.0, 4.0], [2.0, 3.0, 4.0, 5.0], [5.0, 6.0, 7.0, 8.0]], np.float32)
    queries = np.array([[0.5, 0.5], [2.0, 1.0], [3.0, 1.5], [1.25, 0.0]])
    tracker = with_depth_lookup(ZeroMotion())
    state = tracker.init(queries, np.zeros((3, 4), np.float32), 0.0, sensor, depth=depth)
    # By hand: mean of 1, 2, 2, 3; the pixel itself; halfway 5 -> 8; a quarter of the way 2 -> 3.
    np.testing.assert_allclose(state.depth, [2.0, 4.0, 6.5, 2.25])
    uv, z = project(K, state.xyz_cam)
    np.testing.assert_allclose(uv, queries)
    np.testing.assert_allclose(z, state.depth)
    assert tracker.name == "zero+depth"


def test_depth_lookup_follows_the_tracked_point_on_a_plane(scene):
    _, timestamps, events, queries = scene
    plane = 2.0 + 0.01 * PIXELS[0] - 0.02 * PIXELS[1]  # planar in pixels: bilinear is exact
    depths = np.broadcast_to(plane, (STEPS, H, W))
    out = run_tracker(with_depth_lookup(KLT()), queries, REF, timestamps, events, SENSOR, depths=depths)
    xy = out["xy"]
    np.testing.assert_allclose(out["depth"], 2.0 + 0.01 * xy[..., 0] - 0.02 * xy[..., 1], rtol=1e-6)
    uv, z = project(K, out["xyz_cam"].reshape(-1, 3))
    np.testing.assert_allclose(uv, xy.reshape(-1, 2), atol=1e-9)
    np.testing.assert_allclose(z, out["depth"].ravel())


@pytest.mark.parametrize("disparity", [7.0, 6.4])
def test_stereo_matching_recovers_a_known_disparity(scene, disparity):
    blobs, timestamps, events, queries = scene
    # The right camera sits at +b along x: it sees every pixel d px further left.
    _, events_right = stream(blobs, offset_x=-disparity)
    sensor = Sensor(K, W, H, baseline=0.1)
    tracker = with_stereo_matching(KLT())
    out = run_tracker(tracker, queries, REF, timestamps, events, sensor, events_right=events_right)
    assert tracker.name == "klt+stereo"
    np.testing.assert_allclose(out["disparity"], disparity, atol=0.5)
    np.testing.assert_allclose(out["depth"], K[0, 0] * 0.1 / out["disparity"])
    np.testing.assert_allclose(out["xyz_cam"][..., 2], out["depth"])
    uv, _ = project(K, out["xyz_cam"].reshape(-1, 3))
    np.testing.assert_allclose(uv, out["xy"].reshape(-1, 2), atol=1e-9)


def test_registry_builds_every_mode(scene):
    _, timestamps, events, queries = scene
    assert set(BASELINES) == {
        f"{n}{m}" for n in ("zero", "klt", "constvel") for m in ("", "+depth", "+stereo")
    }
    for name, make in BASELINES.items():
        tracker = make()
        assert tracker.name == name
        state = tracker.init(
            queries,
            REF,
            timestamps[0],
            Sensor(K, W, H, baseline=0.1),
            depth=np.ones((H, W)),
            events=events[0],
            events_right=events[0],
        )
        assert isinstance(state, TrackStep) and state.xy.shape == (10, 2)


def test_interface_errors(scene):
    _, timestamps, events, queries = scene
    with pytest.raises(EtsimError, match=r"shape \(N, 2\)"):
        KLT().init(np.zeros((3, 3)), REF, 0.0, SENSOR)
    with pytest.raises(EtsimError, match="outside"):
        ZeroMotion().init(np.array([[W + 1.0, 0.0]]), REF, 0.0, SENSOR)
    with pytest.raises(EtsimError, match="ref_gray has shape"):
        ZeroMotion().init(queries, REF[:-1], 0.0, SENSOR)
    for tracker in (
        ZeroMotion(),
        KLT(),
        ConstantVelocity(),
        with_depth_lookup(KLT()),
        with_stereo_matching(KLT()),
    ):
        with pytest.raises(EtsimError, match="before init"):
            tracker.step(events[1], timestamps[1], depth=np.ones((H, W)), events_right=events[1])
    klt = KLT()
    klt.init(queries, REF, timestamps[1], SENSOR)
    with pytest.raises(EtsimError, match="must increase"):
        klt.step(events[1], timestamps[1])
    with pytest.raises(EtsimError, match="needs the depth map"):
        with_depth_lookup(KLT()).init(queries, REF, 0.0, SENSOR)
    with pytest.raises(EtsimError, match="baseline"):
        with_stereo_matching(KLT()).init(queries, REF, 0.0, SENSOR)
    with pytest.raises(EtsimError, match="right camera"):
        stereo = with_stereo_matching(ZeroMotion())
        stereo.init(queries, REF, 0.0, Sensor(K, W, H, baseline=0.1))
        stereo.step(events[1], 1.0)
    with pytest.raises(EtsimError, match=r"Sensor\.K"):
        Sensor(np.eye(2), W, H)
    with pytest.raises(EtsimError, match="has 2 steps"):
        run_tracker(ZeroMotion(), queries, REF, timestamps, events[:2], SENSOR)
