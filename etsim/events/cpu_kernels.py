"""The pixel model's hot loops compiled for the CPU (numba): one pass per frame, and the events' packing.

:func:`fused_frame` is the CPU's whole frame: per pixel the frame check, lin-log, the exact low-pass,
its curve bound, the leak, the choice of the pixels that can fire and their per-event walk, in one
pass over each block of pixels (the block's values stay in cache between the vectorised front and the
walk of its few firing pixels). The full-frame torch passes of :mod:`etsim.events.pixel_model` (CUDA's
path) took about a dozen passes over each frame for the same work.

The arithmetic is that of the torch model (IEEE float32, the same order of operations), except the
logarithm and exponentials of the front: numba has no vectorised ``log`` / ``exp`` without Intel's
SVML, and its scalar libm calls cost more than the torch passes they replace, so :func:`_log` and
:func:`_exp_expm1` are branch-free float32 versions (musl's ``logf``, Cephes' ``expf`` reduction, both
within about 1 ulp) that LLVM vectorises. torch's CPU ``log`` / ``exp`` / ``expm1`` are SLEEF's
vectorised routines picked at run time by CPU capability, and differ from any other implementation in
the last bit for a good share of inputs, so the two paths' float32 states differ by an ulp or so. An
event's time then moves by that difference over the slope of ``d``: by far under 1 us but on the
slowest slopes (on 200 frames of ``office`` at 346 x 260, about 1 in 1,000 events differs by 1 us and a few
by up to 20, where the float64 reference sides with either), and a crossing that ties with the end of
a piece can fall on either side (there, one pixel of 90,000: 4 events of 2.1 M).

:func:`walk_frame` is the walk alone, over the torch passes' arrays (``passes="torch"`` on the CPU),
with the same per-pixel walk (:func:`_walk_pixel`). Pixels are cut into fixed blocks that write to
their own part of the output, so the events are the same whatever the thread count.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from etsim.events.types import EVENT_DTYPE

#: Pixels per block of the parallel loop; each block writes its events to its own slice.
BLOCK = 2048

_F0, _F1, _HALF, _EIGHTH = np.float32(0.0), np.float32(1.0), np.float32(0.5), np.float32(0.125)
_FMAX = np.float32(np.finfo(np.float32).max)
# musl's logf: log(1 + f) = f - hfsq + s (hfsq + R(s^2)), s = f / (2 + f), k ln2 in two parts
_LG1, _LG2 = np.float32(0.66666662693), np.float32(0.40000972152)
_LG3, _LG4 = np.float32(0.28498786688), np.float32(0.24279078841)
_LN2_HI, _LN2_LO = np.float32(6.9313812256e-01), np.float32(9.0580006145e-06)
# Cephes' expf: y = k ln2 + r, |r| <= ln2 / 2, ln2 = C1 + C2 with k C1 exact
_INV_LN2, _C1, _C2 = np.float32(1.44269504088896341), np.float32(0.693359375), np.float32(-2.12194440e-4)
_EXP_MIN = np.float32(-87.0)  # exp below this is under 2^-125: 2^k stays a normal float
#: Taylor coefficients of expm1 on |r| <= ln2 / 2 (degree 8: the remainder is under 1e-9 of the value)
_E2, _E3, _E4 = np.float32(1 / 2), np.float32(1 / 6), np.float32(1 / 24)
_E5, _E6, _E7, _E8 = np.float32(1 / 120), np.float32(1 / 720), np.float32(1 / 5040), np.float32(1 / 40320)


@intrinsic
def _split(typingctx, x):
    """``(k, m)`` with ``x = 2^k m``, ``m`` in ``[sqrt(2) / 2, sqrt(2))``, for a normal float32 ``x > 0``.

    On the float's bits in int32 (musl's ``logf`` reduction), which LLVM vectorises.
    """
    sig = types.UniTuple(types.float32, 2)(types.float32)

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        ix = builder.add(builder.bitcast(args[0], i32), ir.Constant(i32, 0x3F800000 - 0x3F3504F3))
        k = builder.sitofp(
            builder.sub(builder.ashr(ix, ir.Constant(i32, 23)), ir.Constant(i32, 0x7F)), ir.FloatType()
        )
        m = builder.add(builder.and_(ix, ir.Constant(i32, 0x007FFFFF)), ir.Constant(i32, 0x3F3504F3))
        return context.make_tuple(builder, signature.return_type, [k, builder.bitcast(m, ir.FloatType())])

    return sig, codegen


@intrinsic
def _pow2(typingctx, k):
    """``2^k`` for a whole float32 ``k`` in [-126, 127], built from its bits (vectorisable)."""
    sig = types.float32(types.float32)

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        e = builder.add(builder.fptosi(args[0], i32), ir.Constant(i32, 127))
        return builder.bitcast(builder.shl(e, ir.Constant(i32, 23)), ir.FloatType())

    return sig, codegen


@numba.njit(cache=True, inline="always", error_model="numpy")
def _log(x):
    """``ln x`` for a finite float32 ``x >= 1``, branch-free (musl's ``logf``, within 1 ulp)."""
    k, m = _split(x)
    f = m - _F1
    s = f / (np.float32(2.0) + f)
    z = s * s
    w = z * z
    r = z * (_LG1 + w * _LG3) + w * (_LG2 + w * _LG4)
    hfsq = _HALF * f * f
    return s * (hfsq + r) + k * _LN2_LO - hfsq + f + k * _LN2_HI


@numba.njit(cache=True, inline="always", error_model="numpy")
def _exp_expm1(y):
    """``(exp y, expm1 y)`` for a finite float32 ``y <= 0``, branch-free (about 1 ulp)."""
    y = max(y, _EXP_MIN)
    k = np.floor(y * _INV_LN2 + _HALF)
    r = y - k * _C1 - k * _C2
    p = r * (_F1 + r * (_E2 + r * (_E3 + r * (_E4 + r * (_E5 + r * (_E6 + r * (_E7 + r * _E8)))))))
    scale = _pow2(k)
    return scale * p + scale, scale * p + (scale - _F1)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _linlog(xs, knee, slope):
    """:func:`etsim.events.pixel_model.linlog` of one intensity ``xs`` in DN (``slope = ln(knee) / knee``)."""
    bright = _log(max(xs, knee))
    return bright if xs > knee else xs * slope


@numba.njit(cache=True, inline="always")
def _lowpass_at(s, log0, delta, u0, taus, own_exp):
    """:func:`etsim.events.pixel_model.lowpass_at` for one pixel (``own_exp``: with :func:`_exp_expm1`)."""
    decay = -taus * s
    ex, em1 = _exp_expm1(decay) if own_exp else (math.exp(decay), math.expm1(decay))
    return log0 + delta * s + ex * u0 + em1 * delta / taus


@numba.njit(cache=True, inline="always")
def _node(k, steps, log0, delta, u0, taus, lp_end, own_exp):
    """The low-pass output at ``k / steps`` of the frame (its ends exact: start and ``lp_end``)."""
    if k == 0:
        return log0 + u0
    if k == steps:
        return lp_end
    if steps == 2:
        return _lowpass_at(_HALF, log0, delta, u0, taus, own_exp)
    return _lowpass_at(np.float32(k) / np.float32(steps), log0, delta, u0, taus, own_exp)


@numba.njit(cache=True, inline="always")
def _select_one(lp, d, rd, l0, l1, lk, d_end, bulge, near_on, near_off):
    """Whether a pixel can cross a threshold this frame or owes a reset (a cheap superset).

    Two bounds on ``d`` must both reach a threshold: the hull bound (the filtered signal stays inside
    the hull of its start value and the input's two ends) and the chord bound (``d``'s two ends widened
    by the low-pass bulge, 0 without it). Branch-free, so that its loops compile to SIMD.
    """
    up = max(max(l0, l1) - lp, _F0) + d + lk
    down = d - max(lp - min(l0, l1), _F0)
    hi = max(d, d_end) + bulge
    lo = min(d, d_end) - bulge
    hull = (up >= near_on) | (down <= near_off)
    chord = (hi >= near_on) | (lo <= near_off)
    return (hull & chord) | (rd > _F0)


@numba.njit(cache=True, inline="always")
def _walk_pixel(
    i, d, d_end, rd, lk, le, l0, dl, u, tau, bulge, tolerance, c_on, neg_c_off,
    dt_us, t_ref, one_tol, max_steps, lowpass, own_exp, ev_pixel, ev_t, ev_on, k_ev, end_ev,
):  # fmt: skip
    """Pixel ``i``'s crossings over the frame, piece by piece of its low-pass output.

    The nodes inside the frame take ``exp`` from libm, as the torch walk's ``exp`` gives, or with
    ``own_exp`` from :func:`_exp_expm1`, as the fused pass's front does.

    Writes its events from ``k_ev`` on; returns ``(d, dead-time end, next k_ev)`` at the frame's end,
    ``k_ev`` past ``end_ev`` when they do not fit.
    """
    steps = _F1
    if lowpass:
        steps = min(max(np.ceil(np.sqrt(bulge / tolerance)), _F1), max_steps)
    span = np.float32(dt_us) / steps
    rho = np.float32(t_ref) / span
    n_steps = int(steps)
    node = _node(0, n_steps, l0, dl, u, tau, le, own_exp) if n_steps > 1 else _F0
    for j in range(n_steps):
        if n_steps == 1:
            rise = d_end - d
        else:
            nxt = _node(j + 1, n_steps, l0, dl, u, tau, le, own_exp)
            rise = nxt - node + lk / steps
            node = nxt
        start = span * np.float32(j)
        rel = (rd - start) / span
        tau_s = min(max(rel, _F0), _F1)
        d_s = d if rel <= _F0 else _F0
        level = c_on if rise > _F0 else neg_c_off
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
                    return d, rd, end_ev + 1
                for q in range(m):
                    ev_pixel[k_ev], ev_on[k_ev] = i, rise > _F0
                    ev_t[k_ev] = first + np.float32(q) * every
                    k_ev += 1
                rd = first + (fired - _F1) * every + np.float32(t_ref)
        d = d_s + rise * (_F1 - tau_s) - fired * (level + rise * rho) if rd <= start + span else _F0
    return d, rd, k_ev


@numba.njit(cache=True)
def _select(lp0, diff, ready, log0, log1, leak, lp_end, bulge, near_on, near_off, out_diff, out_ready, walks):
    """Flag the pixels of a block that can fire or owe a reset (:func:`_select_one`); ``d`` at the end.

    Indexed from 0 (numba vectorises ``range(n)``, not ``range(lo, hi)``).
    """
    for i in range(lp0.shape[0]):
        d_end = lp_end[i] - lp0[i] + diff[i] + leak[i]
        walks[i] = _select_one(
            lp0[i], diff[i], ready[i], log0[i], log1[i], leak[i], d_end, bulge[i], near_on[i], near_off[i]
        )
        out_diff[i] = d_end
        out_ready[i] = ready[i]


@numba.njit(cache=True, parallel=True)
def walk_frame(
    lp0, diff, ready, log0, log1, leak, lp_end, taus, delta, u0, bulge,
    tolerance, c_on, neg_c_off, near_on, near_off,
    dt_us, t_ref, one_tol, max_steps, lowpass, cap,
    out_diff, out_ready, walks, ev_pixel, ev_t, ev_on, counts,
):  # fmt: skip
    """The walk of a frame whose signal the torch passes computed: ``d`` at its end, the events.

    Writes the new ``d`` and dead-time end (microseconds from the frame's start) of every pixel to
    ``out_diff`` / ``out_ready``, and block ``b``'s events (pixel, microseconds from the frame's start,
    is ON) from ``b * cap`` on, their number to ``counts[b]``; ``-1`` there when they do not fit
    (the caller retries with a larger ``cap``; the inputs are left untouched).
    """
    n = lp0.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    for b in numba.prange(n_blocks):
        k_ev, end_ev = b * cap, (b + 1) * cap
        lo_i, hi_i = b * BLOCK, min(n, (b + 1) * BLOCK)
        block = slice(lo_i, hi_i)
        _select(
            lp0[block], diff[block], ready[block], log0[block], log1[block], leak[block], lp_end[block],
            bulge[block], near_on[block], near_off[block], out_diff[block], out_ready[block], walks[block],
        )  # fmt: skip
        for i in range(lo_i, hi_i):
            if not walks[i]:
                continue
            dl, u, tau = (delta[i], u0[i], taus[i]) if lowpass else (_F0, _F0, _F1)
            d, rd, k_ev = _walk_pixel(
                i, diff[i], out_diff[i], ready[i], leak[i], lp_end[i], log0[i], dl, u, tau, bulge[i],
                tolerance[i], c_on[i], neg_c_off[i], dt_us, t_ref, one_tol, max_steps, lowpass, False,
                ev_pixel, ev_t, ev_on, k_ev, end_ev,
            )  # fmt: skip
            if k_ev > end_ev:
                break
            out_diff[i], out_ready[i] = d, rd
        counts[b] = k_ev - b * cap if k_ev <= end_ev else -1


@numba.njit(cache=True, error_model="numpy")
def linlog_block(x, knee, slope, full_scale, out_log):
    """Lin-log of linear intensities into ``out_log`` (a block, or a first frame); how many are bad.

    Bad: not finite and >= 0.
    """
    n_bad = 0
    for i in range(x.shape[0]):
        v = x[i]
        n_bad += 0 if (v >= _F0) & (v <= _FMAX) else 1
        out_log[i] = _linlog(v * full_scale, knee, slope)
    return n_bad


@numba.njit(cache=True, error_model="numpy")
def _decay_block(x, knee, full_scale, knee_scale, taus_scale, taus, ex, em1):
    """Each pixel's frame length over its low-pass time constant and ``exp`` / ``expm1`` of minus that.

    v2e's ``inten01`` (``(I_dn + knee) / (255 + knee)``, ``knee_scale`` the divisor) times the frame's
    length and ``2 pi f_c`` (``taus_scale``), as :func:`etsim.events.pixel_model.intensity01` does.
    """
    for i in range(x.shape[0]):
        e = (x[i] * full_scale + knee) / knee_scale * taus_scale
        taus[i] = e
        ex[i], em1[i] = _exp_expm1(-e)


@numba.njit(cache=True, error_model="numpy")
def _state_block(
    log1, lp0, log0, diff, ready, leak, near_on, near_off, dt_s, shift_us, lowpass, taus, ex, em1,
    out_lp, out_diff, out_ready, walks, delta, u0, bulge,
):  # fmt: skip
    """A block's new filtered log, ``d`` and dead-time end, the walkers, and the walk's low-pass terms.

    The low-pass at the frame's end and its curve bound term by term as ``lowpass_at(1, ...)`` and
    ``curve_bound`` of :mod:`etsim.events.pixel_model`; ``shift_us`` is the last frame's length, by
    which the dead times move (to at least -1).
    """
    for i in range(log1.shape[0]):
        l1, l0, lp, d = log1[i], log0[i], lp0[i], diff[i]
        lk = leak[i] * dt_s
        le, bg = l1, _F0
        if lowpass:
            e, dl, u = taus[i], l1 - l0, lp - l0
            le = dl + l0 + ex[i] * u + em1[i] * dl / e
            bg = abs(dl / e + u) * (e * e) * _EIGHTH
            delta[i], u0[i], bulge[i] = dl, u, bg
        d_end = le - lp + d + lk
        rd = max(ready[i] - shift_us, np.float32(-1.0))
        walks[i] = _select_one(lp, d, rd, l0, l1, lk, d_end, bg, near_on[i], near_off[i])
        out_lp[i], out_diff[i], out_ready[i] = le, d_end, rd


@numba.njit(cache=True, parallel=True, error_model="numpy")
def fused_frame(
    x, lp0, log0, diff, ready, leak, tolerance, c_on, neg_c_off, near_on, near_off,
    knee, slope, full_scale, knee_scale, taus_scale, dt_s, shift_us, dt_us, t_ref, one_tol, max_steps,
    lowpass, cap, out_lp, out_log, out_diff, out_ready, ev_pixel, ev_t, ev_on, counts, bad,
):  # fmt: skip
    """One whole frame of every pixel, block by block: the vectorised front, then its walkers' walk.

    Writes the new filtered and raw log intensity, ``d`` and dead-time end (microseconds from the
    frame's start) to ``out_*``, the events and ``counts`` as :func:`walk_frame` does, and each block's
    number of bad intensities to ``bad`` (a block with any is not walked: the frame is refused).
    """
    n = x.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    for b in numba.prange(n_blocks):
        k_ev, end_ev = b * cap, (b + 1) * cap
        lo_i, hi_i = b * BLOCK, min(n, (b + 1) * BLOCK)
        block = slice(lo_i, hi_i)
        walks = np.empty(hi_i - lo_i, np.bool_)
        scratch = np.zeros((6, hi_i - lo_i), np.float32)  # the block's low-pass terms, kept in cache
        taus, delta, u0, bulge, ex, em1 = (
            scratch[0],
            scratch[1],
            scratch[2],
            scratch[3],
            scratch[4],
            scratch[5],
        )
        xb = x[block]
        bad[b] = linlog_block(xb, knee, slope, full_scale, out_log[block])
        if lowpass:
            _decay_block(xb, knee, full_scale, knee_scale, taus_scale, taus, ex, em1)
        _state_block(
            out_log[block], lp0[block], log0[block], diff[block], ready[block], leak[block], near_on[block],
            near_off[block], dt_s, shift_us, lowpass, taus, ex, em1, out_lp[block], out_diff[block],
            out_ready[block], walks, delta, u0, bulge,
        )  # fmt: skip
        for j in range(hi_i - lo_i):
            if bad[b] or not walks[j]:
                continue
            i = lo_i + j
            d, rd, k_ev = _walk_pixel(
                i, diff[i], out_diff[i], out_ready[i], leak[i] * dt_s, out_lp[i], log0[i], delta[j], u0[j],
                taus[j] if lowpass else _F1, bulge[j], tolerance[i], c_on[i], neg_c_off[i],
                dt_us, t_ref, one_tol, max_steps, lowpass, True, ev_pixel, ev_t, ev_on, k_ev, end_ev,
            )  # fmt: skip
            if k_ev > end_ev:
                break
            out_diff[i], out_ready[i] = d, rd
        counts[b] = k_ev - b * cap if k_ev <= end_ev else -1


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


def _event_buffers(n_blocks: int, cap: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Room for ``cap`` events per block: pixel, time, is ON."""
    size = n_blocks * cap
    return np.empty(size, np.int64), np.empty(size, np.float32), np.empty(size, np.bool_)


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
        events = _event_buffers(n_blocks, cap)
        walk_frame(
            lp0, diff, ready, log0, log1, leak, lp_end, taus, delta, u0, bulge,
            pixel["tolerance"], pixel["c_on"], pixel["neg_c_off"], pixel["near_on"], pixel["near_off"],
            dt_us, t_ref, np.float32(one_tol), np.float32(max_steps), lowpass, cap,
            out_diff, out_ready, walks, *events, counts,
        )  # fmt: skip
        if counts.min() >= 0:
            return out_diff, out_ready, *gather_blocks(*events, counts, cap)
        cap *= 4


def fused_events(
    x: np.ndarray,
    state: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    leak: np.ndarray,
    pixel: dict[str, np.ndarray],
    frame: dict[str, float | bool],
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Run :func:`fused_frame` over the whole sensor; the events as (pixel, t, is ON), None for a bad frame.

    ``state`` is the last frame's ``(lp, log, d, dead-time end)``, read only; the new one goes to
    ``out`` (not to be read for a bad frame). ``leak`` is each pixel's leak per second, ``pixel`` the
    frozen per-pixel arrays as for :func:`walk_events`, ``frame`` the scalars: ``knee slope
    full_scale knee_scale taus_scale dt_s shift_us dt_us t_ref one_tol max_steps`` (float32 where the
    kernel computes with them) and ``lowpass``.
    """
    n = x.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    counts, bad = np.zeros(n_blocks, np.int64), np.zeros(n_blocks, np.int64)
    f = frame
    cap = BLOCK
    while True:
        events = _event_buffers(n_blocks, cap)
        fused_frame(
            x, *state, leak, pixel["tolerance"], pixel["c_on"], pixel["neg_c_off"], pixel["near_on"],
            pixel["near_off"], f["knee"], f["slope"], f["full_scale"], f["knee_scale"], f["taus_scale"],
            f["dt_s"], f["shift_us"], f["dt_us"], f["t_ref"], f["one_tol"], f["max_steps"], f["lowpass"], cap,
            *out, *events, counts, bad,
        )  # fmt: skip
        if bad.any():
            return None
        if counts.min() >= 0:
            return gather_blocks(*events, counts, cap)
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
