"""The in-memory event array: tonic's structured layout, so tonic transforms apply unchanged."""

from __future__ import annotations

import numpy as np

#: One event: pixel column ``x``, row ``y``, time ``t`` in integer microseconds, polarity ``p`` (True = ON).
EVENT_DTYPE = np.dtype([("x", np.int16), ("y", np.int16), ("t", np.int64), ("p", bool)])


def make_events(x: np.ndarray, y: np.ndarray, t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A structured event array (N,) of :data:`EVENT_DTYPE` from four equal-length columns."""
    out = np.empty(len(t), dtype=EVENT_DTYPE)
    out["x"], out["y"], out["t"], out["p"] = x, y, t, p
    return out


def to_us(t_s: float | np.ndarray) -> int | np.ndarray:
    """Seconds to the integer microseconds of event timestamps, rounding halves up as the simulator does."""
    us = np.floor(np.asarray(t_s, dtype=np.float64) * 1e6 + 0.5).astype(np.int64)
    return int(us) if us.ndim == 0 else us
