"""Bilinear patch sampling compiled for the CPU (numba): what ``grid_sample`` computes, row by row.

A patch's samples sit at integer offsets from its centre, so all of them share the centre's fractional
part: each patch row is a weighted sum of two image rows and two columns, a contiguous loop that
compiles to SIMD, where ``grid_sample`` weighs every sample on its own and strides across channels
(small_mono window, 240 patches of 10 x 31 x 31 from 346 x 260 frames: 8.3 ms in ``grid_sample``).
Samples off the image read 0 and a NaN or infinite centre reads NaN, as ``grid_sample(padding_mode="zeros",
align_corners=True)`` does. Each patch is written by one thread, so the output does not depend on the
thread count.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Centres farther than this from the origin (px) sample nothing of any image; it also keeps the integer
#: conversion of the patch corner far from overflow.
FAR_PX = 1e6


@numba.njit(cache=True, inline="always")
def _interior(src, x0, y0, weights, dst):
    """One channel's patch ``dst`` (P, P) wholly inside ``src`` (H, W): four taps on contiguous rows.

    The rows are sliced so that the loop indexes from 0 (numba then skips its negative-index wrap and
    the loop vectorises).
    """
    P = dst.shape[0]
    a00, a01, a10, a11 = weights
    for i in range(P):
        top = src[y0 + i, x0 : x0 + P + 1]
        bottom = src[y0 + i + 1, x0 : x0 + P + 1]
        row = dst[i]
        for j in range(P):
            row[j] = a00 * top[j] + a01 * top[j + 1] + a10 * bottom[j] + a11 * bottom[j + 1]


@numba.njit(cache=True, inline="always")
def _border(src, x0, y0, wx, wy, dst):
    """One channel's patch ``dst`` (P, P) that overlaps the edge of ``src``: off-image taps weigh 0."""
    H, W = src.shape
    P = dst.shape[0]
    zero = src.dtype.type(0.0)
    for i in range(P):
        for j in range(P):
            acc = zero
            for dy in range(2):
                y = y0 + i + dy
                if 0 <= y < H:
                    wrow = wy if dy else 1 - wy
                    for dx in range(2):
                        x = x0 + j + dx
                        if 0 <= x < W:
                            acc += wrow * (wx if dx else 1 - wx) * src[y, x]
            dst[i, j] = acc


@numba.njit(cache=True, parallel=True)
def sample_patches(images: np.ndarray, centers: np.ndarray, out: np.ndarray, channel0: int) -> None:
    """Write the patches of ``images`` (B, C, H, W) at ``centers`` (B, N, 2) into ``out[..., channel0:]``.

    ``out`` is (B, N, C_out, P, P) with ``C_out >= channel0 + C``, of the images' dtype; patch pixel
    ``(i, j)`` of point ``n`` samples ``centers[b, n] + (j - P // 2, i - P // 2)``.
    """
    B, C, H, W = images.shape
    N, P = centers.shape[1], out.shape[-1]
    r = P // 2
    for task in numba.prange(B * N):
        b, n = task // N, task % N
        cx, cy = centers[b, n, 0], centers[b, n, 1]
        if not (math.isfinite(cx) and math.isfinite(cy)):  # as grid_sample: NaN or inf reads NaN
            out[b, n, channel0 : channel0 + C] = np.nan
            continue
        if not (abs(cx) < FAR_PX and abs(cy) < FAR_PX):  # every sample is off the image
            out[b, n, channel0 : channel0 + C] = 0
            continue
        fx, fy = math.floor(cx), math.floor(cy)
        wx = images.dtype.type(cx - fx)
        wy = images.dtype.type(cy - fy)
        x0, y0 = int(fx) - r, int(fy) - r
        weights = ((1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy)
        inside = x0 >= 0 and y0 >= 0 and x0 + P < W and y0 + P < H
        for ch in range(C):
            dst = out[b, n, channel0 + ch]
            if inside:
                _interior(images[b, ch], x0, y0, weights, dst)
            else:
                _border(images[b, ch], x0, y0, wx, wy, dst)
