"""The streaming point-tracker interface shared by E-TraMamba and the baselines, and a driver over a sequence.

A tracker is told the sensor and its N queries once (``init`` at ``t0``), then gets each tracking step's
events, those since the previous step (the dataset's step windows ``[t_{k-1}, t_k)``), through ``step``.
Every call returns a :class:`TrackStep` for all N points, lost ones included (confidence 0). Times are
float seconds (the sim clock); event timestamps stay integer microseconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from etsim.errors import EtsimError

#: The optional 3D fields of a :class:`TrackStep`, as ``run_tracker`` stacks them.
OPTIONAL_FIELDS = ("depth", "disparity", "xyz_cam")


@dataclass(frozen=True, eq=False)
class TrackStep:
    """The state of N tracked points at one time: 2D always, 3D where the tracker's mode measures it.

    3D values are NaN for a point whose depth could not be measured at this step.
    """

    xy: np.ndarray  # (N, 2) float64 px, left image
    confidence: np.ndarray  # (N,) float in [0, 1]; 0: lost
    depth: np.ndarray | None = None  # (N,) m, planar z (mono+depth or stereo)
    disparity: np.ndarray | None = None  # (N,) px (stereo)
    xyz_cam: np.ndarray | None = None  # (N, 3) m, left camera frame (OpenCV)

    def __post_init__(self) -> None:
        n = len(self.xy)
        shapes = {"xy": (n, 2), "confidence": (n,), "depth": (n,), "disparity": (n,), "xyz_cam": (n, 3)}
        for name, shape in shapes.items():
            value = getattr(self, name)
            if value is not None and np.shape(value) != shape:
                raise EtsimError(f"TrackStep.{name} has shape {np.shape(value)}, expected {shape}")


@dataclass(frozen=True, eq=False)
class Sensor:
    """What a tracker is told once: left intrinsics ``K`` (3, 3), image size, stereo ``baseline`` in m.

    ``baseline`` None means a mono camera (with or without depth maps); stereo is rectified with the right
    camera at +baseline along the left camera's x (docs/design.md §2).
    """

    K: np.ndarray
    width: int
    height: int
    baseline: float | None = None

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=np.float64)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise EtsimError(f"Sensor.K must be a finite (3, 3) matrix with fx, fy > 0, got {self.K!r}")
        object.__setattr__(self, "K", K)
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise EtsimError(f"Sensor.{name} must be a positive integer, got {value!r}")
        if self.baseline is not None and not (np.isfinite(self.baseline) and self.baseline > 0):
            raise EtsimError(
                f"Sensor.baseline must be a positive number of metres or None, got {self.baseline}"
            )


class PointTracker(Protocol):
    """A streaming tracker of N points: ``init`` once, then one ``step`` per tracking step."""

    name: str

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
        """Start tracking ``queries_xy`` (N, 2) px at ``t0`` s; return the state at ``t0`` (the queries).

        ``ref_gray`` (H, W) float32 linear gray at ``t0``; ``depth`` (H, W) m at ``t0`` (mono+depth);
        ``events`` / ``events_right``: the window that ends at ``t0`` (the dataset's step-0 window), which
        event-frame trackers use as their first frame (without it their first measurement is a step later).
        """
        ...

    def step(
        self,
        events: np.ndarray,
        t: float,
        *,
        depth: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Advance to ``t`` s (> the previous time) with the events since the previous step (EVENT_DTYPE).

        ``depth`` (H, W) m at ``t`` (mono+depth); ``events_right``: the right camera's events (stereo).
        """
        ...


def check_queries(queries_xy: np.ndarray, sensor: Sensor) -> np.ndarray:
    """A copy of the queries as (N, 2) float64, N >= 1; raise unless each lies in ``[0, W-1] x [0, H-1]``."""
    q = np.array(queries_xy, dtype=np.float64)  # a copy: trackers update it in place
    if q.ndim != 2 or q.shape[1] != 2 or len(q) < 1:
        raise EtsimError(f"queries_xy must have shape (N, 2) with N >= 1, got {q.shape}")
    inside = np.isfinite(q).all(axis=1)
    inside &= (q[:, 0] >= 0) & (q[:, 0] <= sensor.width - 1) & (q[:, 1] >= 0) & (q[:, 1] <= sensor.height - 1)
    if not inside.all():
        i = int(np.flatnonzero(~inside)[0])
        raise EtsimError(
            f"query {i} at {q[i].tolist()} lies outside the {sensor.width} x {sensor.height} image"
        )
    return q


def check_image(name: str, image: np.ndarray, sensor: Sensor) -> np.ndarray:
    """``image`` as an array, raising unless its shape is the sensor's (H, W)."""
    image = np.asarray(image)
    if image.shape != (sensor.height, sensor.width):
        raise EtsimError(
            f"{name} has shape {image.shape}, expected (H, W) = ({sensor.height}, {sensor.width})"
        )
    return image


def check_step_time(name: str, previous: float | None, t: float) -> float:
    """``t`` as a float, raising if the tracker ``name`` has no ``init`` yet or ``t`` does not increase."""
    if previous is None:
        raise EtsimError(f"{name}: step() called before init()")
    if not t > previous:
        raise EtsimError(f"{name}: step times must increase, got t={t} after t={previous}")
    return float(t)


def run_tracker(
    tracker: PointTracker,
    queries_xy: np.ndarray,
    ref_gray: np.ndarray,
    timestamps: np.ndarray,
    events: Sequence[np.ndarray],
    sensor: Sensor,
    *,
    depths: np.ndarray | None = None,
    events_right: Sequence[np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """Drive ``tracker`` over a sequence of T steps and stack its states over the steps.

    ``timestamps`` (T,) s; ``events[k]`` the events of ``[t_{k-1}, t_k)``, ``events[0]`` (the window that
    ends at ``t_0``) going to ``init``; ``depths`` (T, H, W) m and ``events_right`` (T arrays) where the
    mode needs them. Returns ``xy`` (T, N, 2) and ``confidence`` (T, N), plus ``depth`` / ``disparity``
    (T, N) and ``xyz_cam`` (T, N, 3) where the tracker gives them.
    """
    timestamps = np.asarray(timestamps, dtype=np.float64)
    T = len(timestamps)
    if timestamps.ndim != 1 or T < 1 or np.any(np.diff(timestamps) <= 0):
        raise EtsimError(
            f"timestamps must be a non-empty increasing (T,) array, got shape {timestamps.shape}"
        )
    given = {"events": events, "depths": depths, "events_right": events_right}
    for key, value in given.items():
        if value is not None and len(value) != T:
            raise EtsimError(f"{key} has {len(value)} steps, but timestamps has T={T}")

    def at(key: str, k: int) -> np.ndarray | None:
        return None if given[key] is None else given[key][k]

    states = [
        tracker.init(
            queries_xy,
            ref_gray,
            float(timestamps[0]),
            sensor,
            depth=at("depths", 0),
            events=events[0],
            events_right=at("events_right", 0),
        )
    ]
    for k in range(1, T):
        states.append(
            tracker.step(
                events[k], float(timestamps[k]), depth=at("depths", k), events_right=at("events_right", k)
            )
        )
    out = {"xy": np.stack([s.xy for s in states]), "confidence": np.stack([s.confidence for s in states])}
    for key in OPTIONAL_FIELDS:
        present = [getattr(s, key) is not None for s in states]
        if all(present):
            out[key] = np.stack([getattr(s, key) for s in states])
        elif any(present):
            raise EtsimError(f"tracker {tracker.name} gave {key} at some steps but not at others")
    return out
