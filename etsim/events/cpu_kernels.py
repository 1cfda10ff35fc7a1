"""The pixel model's hot loops compiled for the CPU (numba): the frame's walk and the events' packing.

The walk is the same arithmetic as the torch walk of :mod:`etsim.events.pixel_model` (IEEE float32,
the same order of operations, so CUDA's torch walk and this kernel agree to the last bits of ``exp``),
written pixel by pixel: on the CPU the walk is thousands of tiny steps over few pixels, where a loop
compiled once takes the selection and the walk from about 2.1 to 0.9 ms per default 346 x 260 frame
(profiled on the events benchmark's frames). Pixels are cut into fixed blocks that write to their
own part of the output, so the events are the same whatever the thread count.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from etsim.events.types import EVENT_DTYPE

#: Pixels per block of the parallel loop; each block writes its events to its own slice.
BLOCK = 2048

_F0, _F1, _HALF = np.float32(0.0), np.float32(1.0), np.float32(0.5)


@numba.njit(cache=True, inline="always")
def _lowpass_at(s, log0, delta, u0, taus):
    """:func:`etsim.events.pixel_model.lowpass_at` for one pixel."""
    decay = -taus * s
    return log0 + delta * s + math.exp(decay) * u0 + math.expm1(decay) * delta / taus


@numba.njit(cache=True, inline="always")
def _node(k, steps, log0, delta, u0, taus, lp_end):
    """The low-pass output at ``k / steps`` of the frame (its ends exact: start and ``lp_end``)."""
    if k == 0:
        return log0 + u0
    if k == steps:
        return lp_end
    if steps == 2:
        return _lowpass_at(_HALF, log0, delta, u0, taus)
    return _lowpass_at(np.float32(k) / np.float32(steps), log0, delta, u0, taus)


@numba.njit(cache=True)
def _select(lp0, diff, ready, log0, log1, leak, lp_end, bulge, near_on, near_off, out_diff, out_ready, walks):
    """Flag the pixels that can cross a threshold or owe a reset; ``d`` at the end of the frame.

    Two bounds on ``d`` must both reach a threshold: the hull bound (the filtered signal stays inside
    the hull of its start value and the input's two ends) and the chord bound (``d``'s two ends widened
    by the low-pass bulge, 0 without it). Branch-free and indexed from 0 (numba vectorises
    ``range(n)``, not ``range(lo, hi)``), so that it compiles to SIMD.
    """
    for i in range(lp0.shape[0]):
        lp, d = lp0[i], diff[i]
        d_end = lp_end[i] - lp + d + leak[i]
        up = max(max(log0[i], log1[i]) - lp, _F0) + d + leak[i]
        down = d - max(lp - min(log0[i], log1[i]), _F0)
        hi = max(d, d_end) + bulge[i]
        lo = min(d, d_end) - bulge[i]
        hull = (up >= near_on[i]) | (down <= near_off[i])
        chord = (hi >= near_on[i]) | (lo <= near_off[i])
        walks[i] = (hull & chord) | (ready[i] > _F0)
        out_diff[i] = d_end
        out_ready[i] = ready[i]


@numba.njit(cache=True, parallel=True)
def walk_frame(
    lp0, diff, ready, log0, log1, leak, lp_end, taus, delta, u0, bulge,
    tolerance, c_on, neg_c_off, near_on, near_off,
    dt_us, t_ref, one_tol, max_steps, lowpass, cap,
    out_diff, out_ready, walks, ev_pixel, ev_t, ev_on, counts,
):  # fmt: skip
    """One frame of every pixel: ``d`` at its end, the walk of those that can fire, their events.

    Writes the new ``d`` and dead-time end (microseconds from the frame's start) of every pixel to
    ``out_diff`` / ``out_ready``, and block ``b``'s events (pixel, microseconds from the frame's start,
    is ON) from ``b * cap`` on, their number to ``counts[b]``; ``-1`` there when they do not fit
    (the caller retries with a larger ``cap``; the inputs are left untouched).
    """
    n = lp0.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    for b in numba.prange(n_blocks):
        k_ev = b * cap
        end_ev = k_ev + cap
        lo_i, hi_i = b * BLOCK, min(n, (b + 1) * BLOCK)
        block = slice(lo_i, hi_i)
        _select(
            lp0[block], diff[block], ready[block], log0[block], log1[block], leak[block], lp_end[block],
            bulge[block], near_on[block], near_off[block], out_diff[block], out_ready[block], walks[block],
        )  # fmt: skip
        for i in range(lo_i, hi_i):
            if not walks[i]:
                continue
            d, lk, le, d_end, rd = diff[i], leak[i], lp_end[i], out_diff[i], ready[i]
            steps = _F1
            if lowpass:
                steps = min(max(np.ceil(np.sqrt(bulge[i] / tolerance[i])), _F1), max_steps)
            span = np.float32(dt_us) / steps
            rho = np.float32(t_ref) / span
            n_steps = int(steps)
            l0, dl, u, tau = log0[i], log1[i], _F0, _F1
            if lowpass:
                dl, u, tau = delta[i], u0[i], taus[i]
            node = _node(0, n_steps, l0, dl, u, tau, le) if n_steps > 1 else _F0
            for j in range(n_steps):
                if n_steps == 1:
                    rise = d_end - d
                else:
                    nxt = _node(j + 1, n_steps, l0, dl, u, tau, le)
                    rise = nxt - node + lk / steps
                    node = nxt
                start = span * np.float32(j)
                rel = (rd - start) / span
                tau_s = min(max(rel, _F0), _F1)
                d_s = d if rel <= _F0 else _F0
                level = c_on[i] if rise > _F0 else neg_c_off[i]
                fired = _F0
                if rel <= _F1 and rise != _F0:
                    tau1 = tau_s + max((level - d_s) / rise, _F0)
                    if tau1 <= one_tol:
                        period = rho + level / rise
                        fired = np.floor((one_tol - tau1) / period) + _F1
                        first = start + tau1 * span
                        every = period * span
                        m = int(fired)
                        if k_ev + m > end_ev:
                            counts[b] = -1
                            k_ev = end_ev + 1
                            break
                        for q in range(m):
                            ev_pixel[k_ev], ev_on[k_ev] = i, rise > _F0
                            ev_t[k_ev] = first + np.float32(q) * every
                            k_ev += 1
                        rd = first + (fired - _F1) * every + np.float32(t_ref)
                d = d_s + rise * (_F1 - tau_s) - fired * (level + rise * rho) if rd <= start + span else _F0
            if k_ev > end_ev:
                break
            out_diff[i], out_ready[i] = d, rd
        if k_ev <= end_ev:
            counts[b] = k_ev - b * cap


@numba.njit(cache=True)
def gather_blocks(ev_pixel, ev_t, ev_on, counts, cap):
    """The events of all blocks, block after block, as contiguous arrays."""
    total = 0
    for c in counts:
        total += c
    pixel, t, on = np.empty(total, np.int64), np.empty(total, np.float32), np.empty(total, np.bool_)
    k = 0
    for b in range(counts.shape[0]):
        lo = b * cap
        for q in range(counts[b]):
            pixel[k], t[k], on[k] = ev_pixel[lo + q], ev_t[lo + q], ev_on[lo + q]
            k += 1
    return pixel, t, on


def walk_events(
    lp0: np.ndarray,
    diff: np.ndarray,
    ready: np.ndarray,
    path: dict[str, np.ndarray | None],
    pixel: dict[str, np.ndarray],
    dt_us: float,
    t_ref: float,
    one_tol: float,
    max_steps: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Run :func:`walk_frame` over the whole sensor; returns (new d, new dead-time end, pixel, t, is ON).

    ``path`` holds the frame's float32 arrays (``log0 log1 leak lp_end`` and, with the low-pass,
    ``frame_taus delta u0 bulge``, else None); ``pixel`` the frozen per-pixel ones (``tolerance c_on
    neg_c_off near_on near_off``).
    """
    n = lp0.shape[0]
    lowpass = path["frame_taus"] is not None
    none = np.zeros(1, np.float32)
    taus, delta, u0 = (path[k] if lowpass else none for k in ("frame_taus", "delta", "u0"))
    bulge = path["bulge"] if lowpass else np.zeros(n, np.float32)
    log0, log1, leak, lp_end = (path[k] for k in ("log0", "log1", "leak", "lp_end"))
    n_blocks = (n + BLOCK - 1) // BLOCK
    out_diff, out_ready = np.empty(n, np.float32), np.empty(n, np.float32)
    counts, walks = np.zeros(n_blocks, np.int64), np.empty(n, np.bool_)
    cap = BLOCK
    while True:
        ev_pixel, ev_t = np.empty(n_blocks * cap, np.int64), np.empty(n_blocks * cap, np.float32)
        ev_on = np.empty(n_blocks * cap, np.bool_)
        walk_frame(
            lp0, diff, ready, log0, log1, leak, lp_end, taus, delta, u0, bulge,
            pixel["tolerance"], pixel["c_on"], pixel["neg_c_off"], pixel["near_on"], pixel["near_off"],
            dt_us, t_ref, np.float32(one_tol), np.float32(max_steps), lowpass, cap,
            out_diff, out_ready, walks, ev_pixel, ev_t, ev_on, counts,
        )  # fmt: skip
        if counts.min() >= 0:
            return out_diff, out_ready, *gather_blocks(ev_pixel, ev_t, ev_on, counts, cap)
        cap *= 4


@numba.njit(cache=True)
def _pack(index, t_ev, on, shift_us, width, out):
    """Events into ``out`` in the stable order of their whole microseconds ``floor(t_ev + shift_us)``.

    One frame's events span few microseconds next to their number, so a counting sort (one pass to
    count, one to place) does it; a long span falls back to a stable merge sort.
    """
    n = index.shape[0]
    t_int = np.empty(n, np.int64)
    for k in range(n):
        t_int[k] = np.int64(np.floor(np.float64(t_ev[k]) + shift_us))
    lo, hi = t_int.min(), t_int.max()
    if hi - lo < 4 * n + 65536:
        slot = np.zeros(hi - lo + 2, np.int64)
        for k in range(n):
            slot[t_int[k] - lo + 1] += 1
        for s in range(1, slot.shape[0]):
            slot[s] += slot[s - 1]
        order = np.empty(n, np.int64)
        for k in range(n):
            order[slot[t_int[k] - lo]] = k
            slot[t_int[k] - lo] += 1
    else:
        order = np.argsort(t_int, kind="mergesort")
    for j in range(n):
        k = order[j]
        out[j]["y"], out[j]["x"] = index[k] // width, index[k] % width
        out[j]["t"], out[j]["p"] = t_int[k], on[k]


def pack_events(index: np.ndarray, t_ev: np.ndarray, on: np.ndarray, t0_us: float, width: int) -> np.ndarray:
    """The structured event array (x, y, t, p) of events given as (pixel, us from ``t0_us``, is ON).

    Sorted by time, stably (a pixel's events keep their order); timestamps round to whole microseconds.
    """
    out = np.empty(len(index), EVENT_DTYPE)
    if len(index):
        _pack(index.astype(np.int64, copy=False), t_ev, on, t0_us + 0.5, width, out)
    return out
