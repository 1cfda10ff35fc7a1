"""A picture of simulated events: at a few tracking steps, the step's events beside its depth."""

from __future__ import annotations

from pathlib import Path

import h5py
import hdf5plugin  # noqa: F401  (Blosc filter of tracking.h5)
import numpy as np

from etsim.events.events_file import EventFile
from etsim.events.representations import event_frame_bgr
from etsim.events.types import to_us
from etsim.viz.contact_sheet import depth_to_bgr, label


def event_sheet(events_path: Path, tracking_path: Path, rows: int = 4) -> np.ndarray:
    """One row per chosen tracking step k: events in [t_{k-1}, t_k) (ON blue, OFF red) | depth at t_k."""
    with h5py.File(tracking_path, "r") as f:
        t, depth = f["t"][:], f["depth"]
        picks = np.linspace(1, len(t) - 1, rows).round().astype(int)
        with EventFile(events_path) as events:
            cells = []
            for k in picks:
                t0, t1 = to_us(t[k - 1]), to_us(t[k])
                ev = events.window(t0, t1)
                frame = event_frame_bgr(ev, events.height, events.width)
                cells.append(
                    np.concatenate(
                        [
                            label(frame, f"t={t[k]:.3f}s {len(ev)} events"),
                            label(depth_to_bgr(depth[k]), "depth"),
                        ],
                        axis=1,
                    )
                )
    return np.concatenate(cells, axis=0)
