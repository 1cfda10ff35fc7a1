"""Classic point-tracking baselines on event frames (tracking-metrics.md §5), and 3D for any of them.

2D trackers: :class:`ZeroMotion` (the lower bound), :class:`KLT` (pyramidal Lucas-Kanade between the event
frames of consecutive steps) and :class:`ConstantVelocity` (one KLT measurement, then extrapolation). They see
events only, never the reference gray frame. 3D wrappers lift any of them: :func:`with_depth_lookup`
(mono+depth: the depth map at the tracked pixel) and :func:`with_stereo_matching` (rectified stereo: NCC of
a left event-frame patch along the same row of the right event frame). :data:`BASELINES` names them all.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import cv2
import numpy as np

from etsim.errors import EtsimError
from etsim.eval.trackers import (
    PointTracker,
    Sensor,
    TrackStep,
    check_image,
    check_queries,
    check_step_time,
)
from etsim.events.representations import event_frame_gray
from etsim.geometry import backproject, bilinear_sample

#: Gaussian blur of the event frames, px: sparse event pixels get defined gradients between them, which
#: widens Lucas-Kanade's basin of convergence and smooths the NCC scores of stereo matching.
FRAME_BLUR_SIGMA = 1.0
#: Lucas-Kanade's stopping rule: 30 iterations or a step under 0.01 px (tracking-metrics.md §5).
LK_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)


def event_image(events: np.ndarray, sensor: Sensor, blur_sigma: float = FRAME_BLUR_SIGMA) -> np.ndarray:
    """The blurred :func:`event_frame_gray` of ``events`` (128 without net events), (H, W) uint8."""
    frame = event_frame_gray(events, sensor.height, sensor.width)
    return cv2.GaussianBlur(frame, (0, 0), blur_sigma) if blur_sigma > 0 else frame


def _first_frame(events: np.ndarray | None, sensor: Sensor, blur_sigma: float) -> np.ndarray | None:
    """The event frame LK starts from: that of the window ending at t0, or None if nothing was recorded.

    A sequence that starts where the recording does has no event before t0; its all-128 frame gives LK
    nothing to follow, and it lost every point at the first step (KLT scored 0 on the 3 such sequences
    of small's test split). Without a frame the points hold until the first step's frame is in.
    """
    if events is None or len(events) == 0:
        return None
    return event_image(events, sensor, blur_sigma)


def bilinear(image: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear samples (N,) of a (H, W) image at points (N, 2); NaN outside ``[0, W-1] x [0, H-1]``."""
    H, W = image.shape
    x, y = xy[:, 0], xy[:, 1]
    inside = np.isfinite(xy).all(axis=1) & (x >= 0) & (x <= W - 1) & (y >= 0) & (y <= H - 1)
    return np.where(inside, bilinear_sample(image, np.where(inside[:, None], xy, 0.0)), np.nan)


class _Tracker2D:
    """The checks every 2D baseline shares: valid arguments, ``init`` before ``step``, increasing times."""

    name: str
    _sensor: Sensor | None = None
    _t: float | None = None

    def _start(
        self,
        queries_xy: np.ndarray,
        ref_gray: np.ndarray,
        t0: float,
        sensor: Sensor,
        depth: np.ndarray | None,
    ) -> np.ndarray:
        """Validate the ``init`` arguments, start the clock at ``t0`` and return the queries (N, 2)."""
        if not isinstance(sensor, Sensor):
            raise EtsimError(f"{self.name}: sensor must be a Sensor, got {type(sensor).__name__}")
        q = check_queries(queries_xy, sensor)
        check_image("ref_gray", ref_gray, sensor)
        if depth is not None:
            check_image("depth", depth, sensor)
        self._sensor, self._t = sensor, float(t0)
        return q

    def _advance(self, t: float) -> Sensor:
        """Move the clock to ``t`` (raising before ``init`` or if ``t`` does not increase); the sensor."""
        self._t = check_step_time(self.name, self._t, t)
        return self._sensor


class ZeroMotion(_Tracker2D):
    """The lower bound: every point stays at its query, with confidence 1."""

    name = "zero"

    def init(
        self,
        queries_xy: np.ndarray,
        ref_gray: np.ndarray,
        t0: float,
        sensor: Sensor,
        *,
        depth: np.ndarray | None = None,
        events: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Store the queries; return them."""
        self._xy = self._start(queries_xy, ref_gray, t0, sensor, depth)
        return TrackStep(self._xy.copy(), np.ones(len(self._xy)))

    def step(
        self,
        events: np.ndarray,
        t: float,
        *,
        depth: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Return the queries again."""
        self._advance(t)
        return TrackStep(self._xy.copy(), np.ones(len(self._xy)))


def _lucas_kanade(
    prev: np.ndarray, frame: np.ndarray, xy: np.ndarray, window: int, levels: int, max_error: float
) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) of ``prev`` tracked into ``frame`` and their confidences (N,), 0 where LK lost them.

    Confidence ``1 - err / max_error`` from LK's mean absolute patch difference (gray levels); a point is
    lost where LK's status is 0, its error reaches ``max_error`` or it leaves the image.
    """
    p1, status, err = cv2.calcOpticalFlowPyrLK(
        prev,
        frame,
        xy.astype(np.float32).reshape(-1, 1, 2),
        None,
        winSize=(window, window),
        maxLevel=levels,
        criteria=LK_CRITERIA,
    )
    p1 = p1.reshape(-1, 2).astype(np.float64)
    H, W = frame.shape
    conf = np.clip(1.0 - err.ravel() / max_error, 0.0, 1.0)
    ok = status.ravel().astype(bool) & np.isfinite(p1).all(axis=1) & (conf > 0)
    ok &= (p1[:, 0] >= 0) & (p1[:, 0] <= W - 1) & (p1[:, 1] >= 0) & (p1[:, 1] <= H - 1)
    return p1, np.where(ok, conf, 0.0)


class KLT(_Tracker2D):
    """OpenCV pyramidal Lucas-Kanade between the (blurred) event frames of consecutive steps.

    Each step's events become :func:`event_image`; every live point moves by LK's flow from the previous
    step's frame. A point LK loses (see :func:`_lucas_kanade`; ``max_error`` in gray levels of the event
    frame: about 2 on a clean translation, 25-65 against an empty frame) keeps its last position with
    confidence 0 for the rest of the sequence: there is no re-detection, as EKLT's ``min_corners: 0``.
    """

    name = "klt"

    def __init__(
        self, window: int = 21, levels: int = 3, max_error: float = 20.0, blur_sigma: float = FRAME_BLUR_SIGMA
    ) -> None:
        if window < 5 or window % 2 == 0:
            raise EtsimError(f"KLT window must be an odd number of pixels >= 5, got {window}")
        if levels < 0 or max_error <= 0 or blur_sigma < 0:
            raise EtsimError(
                f"KLT needs levels >= 0, max_error > 0 and blur_sigma >= 0, "
                f"got {levels}, {max_error}, {blur_sigma}"
            )
        self.window, self.levels, self.max_error, self.blur_sigma = window, levels, max_error, blur_sigma

    def init(
        self,
        queries_xy: np.ndarray,
        ref_gray: np.ndarray,
        t0: float,
        sensor: Sensor,
        *,
        depth: np.ndarray | None = None,
        events: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Store the queries and the first event frame (:func:`_first_frame`, the window ending at t0)."""
        self._xy = self._start(queries_xy, ref_gray, t0, sensor, depth)
        self._conf = np.ones(len(self._xy))
        self._prev = _first_frame(events, sensor, self.blur_sigma)
        return TrackStep(self._xy.copy(), self._conf.copy())

    def step(
        self,
        events: np.ndarray,
        t: float,
        *,
        depth: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Track the live points from the previous event frame into this step's."""
        frame = event_image(events, self._advance(t), self.blur_sigma)
        live = np.flatnonzero(self._conf > 0)
        if self._prev is not None and live.size:
            xy, conf = _lucas_kanade(
                self._prev, frame, self._xy[live], self.window, self.levels, self.max_error
            )
            moved = conf > 0
            self._xy[live[moved]] = xy[moved]
            self._conf[live] = conf
        self._prev = frame
        return TrackStep(self._xy.copy(), self._conf.copy())


class ConstantVelocity(_Tracker2D):
    """The no-appearance motion prior: one KLT velocity per point, extrapolated with no further measurement.

    The velocity is LK's flow between the first two event frames (the window ending at ``t0`` and the first
    step's) over their time apart; afterwards ``xy(t) = query + v (t - t0)`` and the confidence stays that of
    the measurement. A point the measurement loses stays at its query with confidence 0.
    """

    name = "constvel"

    def __init__(self, **klt: float) -> None:
        self._klt = KLT(**klt)

    def init(
        self,
        queries_xy: np.ndarray,
        ref_gray: np.ndarray,
        t0: float,
        sensor: Sensor,
        *,
        depth: np.ndarray | None = None,
        events: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Store the queries and the first event frame (:func:`_first_frame`, the window ending at t0)."""
        self._q = self._start(queries_xy, ref_gray, t0, sensor, depth)
        self._t0, self._velocity, self._conf = float(t0), None, np.ones(len(self._q))
        self._prev = _first_frame(events, sensor, self._klt.blur_sigma)
        self._t_prev = self._t0
        return TrackStep(self._q.copy(), self._conf.copy())

    def step(
        self,
        events: np.ndarray,
        t: float,
        *,
        depth: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Measure the velocity at the first step with a previous frame; extrapolate from then on."""
        sensor = self._advance(t)
        if self._velocity is None:
            frame = event_image(events, sensor, self._klt.blur_sigma)
            if self._prev is not None:
                k = self._klt
                xy, self._conf = _lucas_kanade(self._prev, frame, self._q, k.window, k.levels, k.max_error)
                moved = (self._conf > 0)[:, None]
                self._velocity = np.where(moved, (xy - self._q) / (t - self._t_prev), 0.0)
            self._prev, self._t_prev = frame, float(t)
        if self._velocity is None:
            return TrackStep(self._q.copy(), self._conf.copy())
        return TrackStep(self._q + self._velocity * (t - self._t0), self._conf.copy())


class DepthLookup:
    """Mono+depth 3D for a 2D tracker: the depth map (bilinear) at each tracked pixel, back-projected.

    Needs ``depth`` at ``init`` and every ``step``; points outside the image get NaN depth.
    """

    def __init__(self, tracker: PointTracker) -> None:
        self.tracker = tracker
        self.name = f"{tracker.name}+depth"
        self._sensor: Sensor | None = None

    def init(
        self,
        queries_xy: np.ndarray,
        ref_gray: np.ndarray,
        t0: float,
        sensor: Sensor,
        *,
        depth: np.ndarray | None = None,
        events: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Start the 2D tracker; look up the queries' depth."""
        if depth is None:
            raise EtsimError(f"{self.name}: init() needs the depth map at t0 (mono+depth mode)")
        state = self.tracker.init(
            queries_xy, ref_gray, t0, sensor, depth=depth, events=events, events_right=events_right
        )
        self._sensor = sensor
        return self._lift(state, depth)

    def step(
        self,
        events: np.ndarray,
        t: float,
        *,
        depth: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Step the 2D tracker; look up the tracked points' depth in this step's map."""
        if self._sensor is None:
            raise EtsimError(f"{self.name}: step() called before init()")
        if depth is None:
            raise EtsimError(f"{self.name}: step() needs the depth map at t (mono+depth mode)")
        return self._lift(self.tracker.step(events, t, depth=depth, events_right=events_right), depth)

    def _lift(self, state: TrackStep, depth: np.ndarray) -> TrackStep:
        """``state`` with depth and camera-frame points."""
        z = bilinear(check_image("depth", depth, self._sensor), state.xy)
        return replace(state, depth=z, xyz_cam=backproject(self._sensor.K, state.xy, z))


def epipolar_disparity(
    left: np.ndarray, right: np.ndarray, xy: np.ndarray, patch: int, max_disparity: int, min_score: float
) -> np.ndarray:
    """Disparity (N,) px of each left point by NCC along its row of the rectified right image; NaN: no match.

    The ``patch`` x ``patch`` left patch at the exact (subpixel) point is compared by ``TM_CCOEFF_NORMED``
    with the right image at ``u_r = u - d`` for integer ``d`` in ``[0, min(max_disparity, floor(u))]``; the
    best score, refined by a parabola through its neighbours, gives ``d``. No match where the left patch is
    flat (no events near the point), the best score is under ``min_score``, or the point is off the image.
    """
    H, W = left.shape
    out = np.full(len(xy), np.nan)
    for i, (x, y) in enumerate(xy):
        if not (np.isfinite(x) and np.isfinite(y) and 0 <= x <= W - 1 and 0 <= y <= H - 1):
            continue
        d_max = min(max_disparity, int(np.floor(x)))
        template = cv2.getRectSubPix(left, (patch, patch), (float(x), float(y)))
        if d_max < 1 or template.std() < 1e-3:
            continue
        # Strip column j lies at u = x - d_max - patch // 2 + j, so match k is centred at u_r = x - d_max + k.
        strip = cv2.getRectSubPix(right, (patch + d_max, patch), (float(x) - d_max / 2, float(y)))
        scores = cv2.matchTemplate(strip, template, cv2.TM_CCOEFF_NORMED).ravel()
        k = int(np.argmax(scores))
        if scores[k] < min_score:
            continue
        offset = 0.0
        if 0 < k < len(scores) - 1:
            s0, s1, s2 = scores[k - 1 : k + 2]
            curvature = s0 - 2 * s1 + s2
            offset = 0.5 * (s0 - s2) / curvature if curvature < 0 else 0.0
        out[i] = d_max - (k + offset)
    return out


class StereoMatching:
    """Rectified-stereo 3D for a 2D tracker: per step, :func:`epipolar_disparity` on the event frames.

    Left and right event frames are :func:`event_image` of each camera's events of the step; depth is
    ``fx b / d`` (NaN where no match or ``d <= 0``). The 2D confidence is the wrapped tracker's. Needs
    ``Sensor.baseline`` and ``events_right`` at every ``step``; without both windows at ``init`` the state
    at ``t0`` has NaN 3D.
    """

    def __init__(
        self,
        tracker: PointTracker,
        patch: int = 21,
        max_disparity: int = 192,
        min_score: float = 0.5,
        blur_sigma: float = FRAME_BLUR_SIGMA,
    ) -> None:
        if patch < 3 or patch % 2 == 0 or max_disparity < 1:
            raise EtsimError(
                f"stereo needs an odd patch >= 3 and max_disparity >= 1, got {patch}, {max_disparity}"
            )
        self.tracker = tracker
        self.name = f"{tracker.name}+stereo"
        self.patch, self.max_disparity, self.min_score, self.blur_sigma = (
            patch,
            max_disparity,
            min_score,
            blur_sigma,
        )
        self._sensor: Sensor | None = None

    def init(
        self,
        queries_xy: np.ndarray,
        ref_gray: np.ndarray,
        t0: float,
        sensor: Sensor,
        *,
        depth: np.ndarray | None = None,
        events: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Start the 2D tracker; match the queries in the windows ending at ``t0`` if given."""
        if not isinstance(sensor, Sensor) or sensor.baseline is None:
            raise EtsimError(f"{self.name}: stereo mode needs a Sensor with a baseline")
        state = self.tracker.init(
            queries_xy, ref_gray, t0, sensor, depth=depth, events=events, events_right=events_right
        )
        self._sensor = sensor
        if events is None or events_right is None:
            nan = np.full(len(state.xy), np.nan)
            return replace(state, depth=nan, disparity=nan.copy(), xyz_cam=np.full((len(nan), 3), np.nan))
        return self._lift(state, events, events_right)

    def step(
        self,
        events: np.ndarray,
        t: float,
        *,
        depth: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Step the 2D tracker; match the tracked points in this step's left and right event frames."""
        if self._sensor is None:
            raise EtsimError(f"{self.name}: step() called before init()")
        if events_right is None:
            raise EtsimError(f"{self.name}: step() needs the right camera's events (stereo mode)")
        state = self.tracker.step(events, t, depth=depth, events_right=events_right)
        return self._lift(state, events, events_right)

    def _lift(self, state: TrackStep, events: np.ndarray, events_right: np.ndarray) -> TrackStep:
        """``state`` with disparity, depth and camera-frame points."""
        s = self._sensor
        left = event_image(events, s, self.blur_sigma).astype(np.float32)
        right = event_image(events_right, s, self.blur_sigma).astype(np.float32)
        d = epipolar_disparity(left, right, state.xy, self.patch, self.max_disparity, self.min_score)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(d > 0, s.K[0, 0] * s.baseline / d, np.nan)
        return replace(state, disparity=d, depth=z, xyz_cam=backproject(s.K, state.xy, z))


def with_depth_lookup(tracker: PointTracker) -> DepthLookup:
    """``tracker`` in mono+depth mode (name ``"<name>+depth"``)."""
    return DepthLookup(tracker)


def with_stereo_matching(tracker: PointTracker, **kwargs: float) -> StereoMatching:
    """``tracker`` in stereo mode (name ``"<name>+stereo"``); ``kwargs`` go to :class:`StereoMatching`."""
    return StereoMatching(tracker, **kwargs)


_BASE: dict[str, Callable[[], PointTracker]] = {"zero": ZeroMotion, "klt": KLT, "constvel": ConstantVelocity}
#: Every baseline by name: the 2D ones (``zero``, ``klt``, ``constvel``) and each in ``+depth`` / ``+stereo``.
BASELINES: dict[str, Callable[[], PointTracker]] = {
    **_BASE,
    **{f"{n}+depth": (lambda f=f: with_depth_lookup(f())) for n, f in _BASE.items()},
    **{f"{n}+stereo": (lambda f=f: with_stereo_matching(f())) for n, f in _BASE.items()},
}
