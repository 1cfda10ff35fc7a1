"""Event tensors for one tracking step [t0, t1) and event frames, as pure functions of an event array.

The three learning representations share DeepEvT's layout: shape ``(2 * bins, H, W)`` float32, channel
``2 * b + p`` for temporal bin ``b`` and polarity ``p`` (0 = OFF, 1 = ON). Events are selected from the
time-sorted array by ``searchsorted``: those outside [t0, t1) are ignored, those inside must lie in the image.
"""

from __future__ import annotations

import operator
from collections.abc import Callable

import numba
import numpy as np

from etsim.errors import ConfigError, EtsimError
from etsim.events.types import EVENT_DTYPE, make_events


def _check_events(events: np.ndarray) -> None:
    """Raise unless ``events`` is a 1-D, time-sorted array of :data:`EVENT_DTYPE`."""
    dtype = getattr(events, "dtype", type(events).__name__)
    if not isinstance(events, np.ndarray) or events.dtype != EVENT_DTYPE or events.ndim != 1:
        raise EtsimError(f"events must be a 1-D array of EVENT_DTYPE {EVENT_DTYPE}, got {dtype}")
    unsorted = np.flatnonzero(np.diff(events["t"]) < 0)
    if unsorted.size:
        i = int(unsorted[0])
        raise EtsimError(
            f"events must be sorted by t: t[{i}]={events['t'][i]} > t[{i + 1}]={events['t'][i + 1]}"
        )


def _check_image(events: np.ndarray, height: int, width: int) -> None:
    """Raise unless the image size is positive and every event's pixel lies inside it."""
    if height < 1 or width < 1:
        raise EtsimError(f"image size must be positive, got height={height}, width={width}")
    for name, size in (("x", width), ("y", height)):
        bad = np.flatnonzero((events[name] < 0) | (events[name] >= size))
        if bad.size:
            raise EtsimError(f"event {name}={events[name][bad[0]]} outside the image (0 <= {name} < {size})")


def _window(events: np.ndarray, t0: int, t1: int, height: int, width: int, bins: int) -> np.ndarray:
    """Validate the arguments and return the events with t0 <= t < t1 (a slice: t is sorted)."""
    try:
        t0, t1, bins = operator.index(t0), operator.index(t1), operator.index(bins)
    except TypeError as err:
        raise EtsimError(f"t0, t1 (integer microseconds) and bins must be integers: {err}") from None
    if t1 <= t0:
        raise EtsimError(f"time window must have t1 > t0, got t0={t0}, t1={t1}")
    if bins < 1:
        raise EtsimError(f"bins must be >= 1, got {bins}")
    _check_events(events)
    i0, i1 = np.searchsorted(events["t"], (t0, t1), side="left")
    window = events[i0:i1]
    _check_image(window, height, width)
    return window


def _flat_index(events: np.ndarray, channel: np.ndarray, height: int, width: int) -> np.ndarray:
    """Index into a raveled ``(C, H, W)`` array of each event's ``(channel, y, x)`` cell."""
    return (channel.astype(np.int64) * height + events["y"]) * width + events["x"]


def _bin_channel(events: np.ndarray, t0: int, t1: int, bins: int) -> np.ndarray:
    """Channel ``2 * b + p`` with ``b = floor(bins * (t - t0) / (t1 - t0))``, exact in integer arithmetic."""
    return 2 * ((events["t"] - t0) * bins // (t1 - t0)) + events["p"]


def sbt_max(events: np.ndarray, t0: int, t1: int, height: int, width: int, bins: int = 5) -> np.ndarray:
    """SBT-Max: per (bin, polarity, pixel) the latest event's time in the window, as DeepEvT's time surface.

    Follows the ``time_surfaces_v2_{bins}`` generator of uzh-rpg/deep_ev_tracker,
    ``data_preparation/real/prepare_ec_subseq.py`` (``prepare_data``, "Generate time surfaces"): the window
    is split into ``bins`` equal bins, bin ``b`` holding ``t0 + b*dt/bins <= t < t0 + (b+1)*dt/bins`` with
    ``dt = t1 - t0`` (an event on a bin edge goes to the later bin); looping over the time-sorted events each
    overwrites ``S[2*b + p, y, x] = (t - t0) / dt``, so a cell keeps its latest, i.e. maximum, time::

        S[2*b + p, y, x] = max over its events of (t - t0) / (t1 - t0),   0 where the cell has no event.

    The time is thus relative to the window start and divided by the window length (values of bin ``b`` lie
    in [b/bins, (b+1)/bins)), and an event at exactly ``t0`` stores 0, like an empty cell, as in DeepEvT.
    Deviations: bin edges are exact integer arithmetic (DeepEvT compares float seconds); DeepEvT's synthetic
    generator (``data_preparation/synthetic/generate_event_representations.py``) uses (start, end] bins
    instead; DeepEvT writes (H, W, C) and skips out-of-image events, where this returns (C, H, W) and raises.
    """
    window = _window(events, t0, t1, height, width, bins)
    rel = window["t"] - t0
    out = np.zeros(2 * bins * height * width, dtype=np.float32)
    idx = _flat_index(window, _bin_channel(window, t0, t1, bins), height, width)
    np.maximum.at(out, idx, (rel / (t1 - t0)).astype(np.float32))
    return out.reshape(2 * bins, height, width)


#: Pixels per task of :func:`accumulate_sbt_max`'s parallel loop.
MERGE_BLOCK = 8192


def merge_sbt_max(tensors: np.ndarray) -> np.ndarray:
    """The SBT-Max (2 B, H, W) of ``s`` consecutive equal windows from their tensors (s, 2 B, H, W).

    The merged window's bin ``b`` spans the windows' bins ``b s .. b s + s - 1`` in time order; a value
    ``v`` of window ``i`` is the time ``(i + v) / s`` of the merged one (float32), and each cell keeps the
    maximum, as :func:`sbt_max` of the whole span does. Exact, except for an event exactly at an inner
    window's start, which that window stores as 0 (empty). Lets training see a camera ``s`` times faster
    from the same data, and the E-TraMamba agent step its tracker every ``s`` env steps (window by window,
    :func:`accumulate_sbt_max`).
    """
    tensors = np.asarray(tensors)
    out = np.zeros(tensors.shape[1:], np.float32)
    for i, tensor in enumerate(tensors):
        accumulate_sbt_max(out, tensor, i, len(tensors))
    return out


def accumulate_sbt_max(out: np.ndarray, tensor: np.ndarray, i: int, s: int) -> None:
    """Merge window ``i`` (of ``s``) of :func:`merge_sbt_max` into ``out`` (2 B, H, W), in place.

    ``out`` starts as zeros; after windows ``0 .. s-1`` in any order it is ``merge_sbt_max`` of them,
    bit for bit. Compiled (numba, one pass over the window, no stacking): the agent merges each
    observation as it arrives, where stacking four 346 x 260 tensors and merging them took 6 ms.
    """
    if not 0 <= i < s:
        raise EtsimError(f"accumulate_sbt_max: window index must be in [0, {s}), got {i}")
    if out.dtype != np.float32 or not out.flags.c_contiguous or out.shape != tensor.shape:
        raise EtsimError(
            f"accumulate_sbt_max: out must be a C-contiguous float32 array of the window's shape "
            f"{tensor.shape}, got {out.dtype} {out.shape}"
        )
    if out.ndim != 3 or out.shape[0] % 2:
        raise EtsimError(f"accumulate_sbt_max: an SBT-Max tensor is (2 B, H, W), got {out.shape}")
    _accumulate(out, np.ascontiguousarray(tensor, dtype=np.float32), i, s)


@numba.njit(cache=True, parallel=True)
def _accumulate(out: np.ndarray, tensor: np.ndarray, i: int, s: int) -> None:
    """:func:`accumulate_sbt_max`: window ``i``'s bin ``bb`` is a part of merged bin ``(i B + bb) // s``."""
    C = tensor.shape[0]
    bins = C // 2
    shift, scale, zero = np.float32(i), np.float32(s), np.float32(0)
    src_rows, dst_rows = tensor.reshape(C, -1), out.reshape(C, -1)
    n = src_rows.shape[1]
    for block in numba.prange((n + MERGE_BLOCK - 1) // MERGE_BLOCK):  # a block owns its pixels' cells
        lo, hi = block * MERGE_BLOCK, min(n, (block + 1) * MERGE_BLOCK)
        for c in range(C):  # several of the window's bins may share a merged bin: not parallel
            src, dst = src_rows[c, lo:hi], dst_rows[2 * ((i * bins + c // 2) // s) + c % 2, lo:hi]
            for x in range(hi - lo):
                v = src[x]
                m = (v + shift) / scale if v > 0 else zero
                dst[x] = max(dst[x], m)


def events_from_sbt(tensor: np.ndarray, t0: int, t1: int) -> np.ndarray:
    """The events an SBT-Max tensor (2 B, H, W) of ``[t0, t1)`` keeps, time-sorted: :func:`sbt_max`'s inverse.

    Each non-zero cell ``(2 b + p, y, x)`` is the latest event of its bin, polarity and pixel, at
    ``t0 + round(value * (t1 - t0))`` us; the others of that cell are gone, and an event exactly at ``t0``
    stores 0 like an empty cell and is not recovered. What an agent sees of the EventVO observation as
    events (``sbt_max`` of the result is the input again).
    """
    flat = tensor.ravel()
    cell = np.flatnonzero(flat != 0)  # faster than np.nonzero of the 3-D array
    value = flat[cell]
    channel, pixel = np.divmod(cell, tensor.shape[1] * tensor.shape[2])
    y, x = np.divmod(pixel, tensor.shape[2])
    rel = np.minimum(np.rint(value.astype(np.float64) * (t1 - t0)).astype(np.int64), t1 - t0 - 1)
    # a window under 65536 us sorts as uint16, which numpy's stable sort does by radix, in linear time
    order = np.argsort(rel.astype(np.uint16) if t1 - t0 <= 1 << 16 else rel, kind="stable")
    return make_events(x[order], y[order], t0 + rel[order], (channel[order] % 2) == 1)


def polarity_count_stack(
    events: np.ndarray, t0: int, t1: int, height: int, width: int, bins: int = 5
) -> np.ndarray:
    """Number of events per (bin, polarity, pixel): DeepEvT's event stack split by polarity, channel 2*b+p.

    Bins as in :func:`sbt_max` (edge events go to the later bin); DeepEvT's own event stack sums the signed
    polarity ``2p - 1`` into ``bins`` channels instead.
    """
    window = _window(events, t0, t1, height, width, bins)
    idx = _flat_index(window, _bin_channel(window, t0, t1, bins), height, width)
    counts = np.bincount(idx, minlength=2 * bins * height * width)
    return counts.reshape(2 * bins, height, width).astype(np.float32)


def voxel_grid(
    events: np.ndarray,
    t0: int,
    t1: int,
    height: int,
    width: int,
    bins: int = 5,
    normalize: bool = False,
) -> np.ndarray:
    """Temporally bilinear voxel grid per polarity after E-RAFT's ``VoxelGrid``, channel 2*b+p.

    As in uzh-rpg/E-RAFT ``utils/dsec_utils.py`` ``VoxelGrid.convert``, ``t_n = (bins-1) * (t-t0) / (t1-t0)``
    and an event adds ``1 - |t_n - b|`` to bins ``b = floor(t_n)`` and ``floor(t_n) + 1`` (integer pixels:
    spatial weight 1). Deviations: ON and OFF events fill separate grids with weight +1 (E-RAFT: one grid,
    ``2p - 1``), and ``t_n`` spans the window [t0, t1), not the first to the last event. ``normalize`` is
    E-RAFT's rule over the whole tensor: its non-zero entries become ``(v - mean) / std`` (torch's default,
    unbiased std), or only ``v - mean`` when that std is not positive (one non-zero entry included).
    """
    window = _window(events, t0, t1, height, width, bins)
    size = 2 * bins * height * width
    t_n = (bins - 1) * (window["t"] - t0) / (t1 - t0)
    low = np.floor(t_n).astype(np.int64)
    frac = t_n - low
    high = low + 1 < bins
    grid = np.bincount(
        _flat_index(window, 2 * low + window["p"], height, width), weights=1.0 - frac, minlength=size
    )
    grid += np.bincount(
        _flat_index(window[high], 2 * (low[high] + 1) + window["p"][high], height, width),
        weights=frac[high],
        minlength=size,
    )
    if normalize:
        nonzero = grid != 0
        values = grid[nonzero]
        if values.size:
            std = values.std(ddof=1) if values.size > 1 else 0.0
            values = values - values.mean()
            grid[nonzero] = values / std if std > 0 else values
    return grid.reshape(2 * bins, height, width).astype(np.float32)


#: The learning representations by name, each ``f(events, t0, t1, height, width, bins)`` -> (2*bins, H, W).
REPRESENTATIONS: dict[str, Callable[..., np.ndarray]] = {
    "sbt_max": sbt_max,
    "count": polarity_count_stack,
    "voxel": voxel_grid,
}

#: The default, as DeepEvT's (its ``time_surfaces_v2_5``): the latest time keeps sub-bin timing that
#: counts lose, and, unlike the voxel grid, it needs no normalisation that depends on the whole window.
DEFAULT_REPRESENTATION = "sbt_max"


def represent(
    name: str, events: np.ndarray, t0: int, t1: int, height: int, width: int, bins: int = 5
) -> np.ndarray:  # the trackers pick ``name`` from their config; DEFAULT_REPRESENTATION otherwise
    """The representation ``name`` (a key of :data:`REPRESENTATIONS`) of the events in [t0, t1)."""
    if name not in REPRESENTATIONS:
        raise ConfigError(f"unknown event representation {name!r}; valid: {', '.join(REPRESENTATIONS)}")
    return REPRESENTATIONS[name](events, t0, t1, height, width, bins=bins)


def _on_off_counts(events: np.ndarray, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated per-pixel ON and OFF event counts, each (H, W) int64."""
    _check_events(events)
    _check_image(events, height, width)
    idx = events["y"].astype(np.int64) * width + events["x"]
    on = np.bincount(idx[events["p"]], minlength=height * width).reshape(height, width)
    off = np.bincount(idx[~events["p"]], minlength=height * width).reshape(height, width)
    return on, off


def event_frame(events: np.ndarray, height: int, width: int) -> np.ndarray:
    """Signed event count ``#ON - #OFF`` per pixel over all given events, (H, W) int32."""
    on, off = _on_off_counts(events, height, width)
    return (on - off).astype(np.int32)


def event_frame_gray(events: np.ndarray, height: int, width: int, clip: int = 4) -> np.ndarray:
    """Event frame as a uint8 image for classic trackers (e.g. KLT): 128 without net events.

    ``128 + round(127 * c / clip)`` for the signed count ``c`` clipped to [-clip, clip]: ON brighter, OFF
    darker, ``clip`` net events saturate at 255 / 1.
    """
    if clip < 1:
        raise EtsimError(f"clip must be >= 1, got {clip}")
    net = np.clip(event_frame(events, height, width), -clip, clip)
    return (128 + np.rint(127 * net / clip)).astype(np.uint8)


def event_frame_bgr(events: np.ndarray, height: int, width: int) -> np.ndarray:
    """Event frame for display, (H, W, 3) uint8 BGR: white background, blue where ON, red where OFF events.

    The rule of E-RAFT's ``utils/visualization.py`` ``events_to_event_image``: red where ``#OFF >= #ON`` and
    ``#OFF > 0``, blue where ``#ON > #OFF``.
    """
    on, off = _on_off_counts(events, height, width)
    image = np.full((height, width, 3), 255, dtype=np.uint8)
    image[(off >= on) & (off > 0)] = (0, 0, 255)
    image[on > off] = (255, 0, 0)
    return image
