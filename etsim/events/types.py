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
