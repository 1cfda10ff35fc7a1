"""The paper's Algorithm 1: greedy, non-overlapping selection of training windows and their tracked points.

For each start frame, the lengths are tried longest first; a window is accepted when enough points stay
visible, move neither too little nor too much and keep a valid depth over the whole window. Accepted
windows never overlap, so start frames inside an accepted window are skipped.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydantic import Field, field_validator, model_validator

from etsim.config import StrictModel

WindowFn = Callable[[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]]


class SelectionConfig(StrictModel):
    """Thresholds of Algorithm 1; the defaults are the paper's values for EvD-PointOdyssey."""

    lengths: tuple[int, ...] = Field(
        (30, 24, 16, 12), description="window lengths in frames, tried in this order (longest first)"
    )
    max_points: int = Field(
        30, ge=1, description="most points kept per sequence; extra valid points are capped"
    )
    min_points: int = Field(1, ge=1, description="fewest valid points for a window to be accepted")
    max_step_px: float = Field(12.0, gt=0, description="largest allowed inter-frame displacement, pixels")
    mean_step_px: tuple[float, float] = Field(
        (2.0, 12.0), description="[lo, hi] allowed mean inter-frame displacement, pixels (inclusive)"
    )
    depth_m: tuple[float, float] = Field(
        (0.9, 50.0), description="[lo, hi] allowed depth at every frame of the window, metres (inclusive)"
    )

    @field_validator("lengths")
    @classmethod
    def _check_lengths(cls, lengths: tuple[int, ...]) -> tuple[int, ...]:
        if not lengths:
            raise ValueError("give at least one window length")
        if min(lengths) < 2:
            raise ValueError(f"each length must be >= 2 frames (got {list(lengths)})")
        if any(a <= b for a, b in itertools.pairwise(lengths)):
            raise ValueError(f"must be strictly decreasing, longest first (got {list(lengths)})")
        return lengths

    @field_validator("mean_step_px", "depth_m")
    @classmethod
    def _check_range(cls, bounds: tuple[float, float]) -> tuple[float, float]:
        lo, hi = bounds
        if not 0 <= lo <= hi:
            raise ValueError(f"need 0 <= lo <= hi (got [{lo}, {hi}])")
        return bounds

    @model_validator(mode="after")
    def _check_counts(self) -> SelectionConfig:
        if self.min_points > self.max_points:
            raise ValueError(f"min_points ({self.min_points}) must not exceed max_points ({self.max_points})")
        return self


@dataclass(frozen=True)
class Sequence:
    """One accepted window ``[start, start + length)`` and the indices of its kept points."""

    start: int
    length: int
    points: np.ndarray  # (N,) int64 indices into the point axis, sorted ascending


def window_points(
    trajs_2d: np.ndarray, visibs: np.ndarray, depths: np.ndarray, cfg: SelectionConfig
) -> np.ndarray:
    """Indices of points valid over a whole window (arrays already cut to it: (l,N,2), (l,N), (l,N)).

    Valid: visible (v = 1) and finite in position at every frame, max step <= ``max_step_px``, mean step in
    ``mean_step_px`` and depth in ``depth_m`` at every frame. NaN anywhere makes a point invalid.
    """
    trajs_2d = np.asarray(trajs_2d, dtype=np.float64)
    depths = np.asarray(depths, dtype=np.float64)
    steps = np.linalg.norm(np.diff(trajs_2d, axis=0), axis=-1)  # (l-1, N); NaN where a position is NaN
    d_max, d_avg = steps.max(axis=0), steps.mean(axis=0)
    lo_step, hi_step = cfg.mean_step_px
    lo_depth, hi_depth = cfg.depth_m
    valid = (
        np.all(np.asarray(visibs) == 1, axis=0)
        & np.all(np.isfinite(trajs_2d), axis=(0, 2))
        & (d_max <= cfg.max_step_px)
        & (d_avg >= lo_step)
        & (d_avg <= hi_step)
        & np.all(np.isfinite(depths) & (depths >= lo_depth) & (depths <= hi_depth), axis=0)
    )
    return np.flatnonzero(valid).astype(np.int64)


def cap_points(trajs_2d_window: np.ndarray, valid_idx: np.ndarray, max_points: int) -> np.ndarray:
    """Keep at most ``max_points`` of ``valid_idx``, spread out by farthest-point sampling at the first frame.

    Deterministic: seeded from the lowest valid index, each next pick is the point farthest (Euclidean) from
    those already picked, ties going to the lowest index. Returns the picks sorted ascending.
    """
    valid_idx = np.sort(np.asarray(valid_idx, dtype=np.int64))
    if len(valid_idx) <= max_points:
        return valid_idx
    pos = np.asarray(trajs_2d_window, dtype=np.float64)[0, valid_idx]  # (M, 2), finite for valid points
    picked = np.zeros(len(valid_idx), dtype=bool)
    min_d2 = np.full(len(valid_idx), np.inf)
    nxt = 0
    for _ in range(max_points):
        picked[nxt] = True
        min_d2 = np.minimum(min_d2, np.sum((pos - pos[nxt]) ** 2, axis=1))
        min_d2[picked] = -1.0
        nxt = int(np.argmax(min_d2))  # first maximum: the lowest index among ties
    return valid_idx[picked]


def select_sequences(n_frames: int, window: WindowFn, cfg: SelectionConfig) -> list[Sequence]:
    """Algorithm 1: for each start frame try each length, accept the first window with enough valid points.

    ``window(s, l)`` returns (trajs_2d (l,N,2), visibs (l,N) bool, depths (l,N) float) of the candidate
    points for a window starting at frame s; the point set may differ per start frame. Only windows that fit
    (s + l <= n_frames) and do not overlap an accepted one are tried.
    """
    sequences: list[Sequence] = []
    free_from = 0  # windows are accepted in start order, so overlap means starting before the last end
    for s in range(n_frames):
        if s < free_from:
            continue
        for length in cfg.lengths:
            if s + length > n_frames:
                continue
            trajs_2d, visibs, depths = window(s, length)
            if len(trajs_2d) != length:
                raise ValueError(f"window({s}, {length}) returned {len(trajs_2d)} frames, expected {length}")
            valid = window_points(trajs_2d, visibs, depths, cfg)
            if len(valid) >= cfg.min_points:
                sequences.append(Sequence(s, length, cap_points(trajs_2d, valid, cfg.max_points)))
                free_from = s + length
                break
    return sequences


def select_from_tracks(
    trajs_2d: np.ndarray, visibs: np.ndarray, depths: np.ndarray, cfg: SelectionConfig
) -> list[Sequence]:
    """Algorithm 1 over one fixed point set of (T,N,2) positions, (T,N) visibility and (T,N) depth."""
    trajs_2d, visibs, depths = np.asarray(trajs_2d), np.asarray(visibs), np.asarray(depths)
    per_point = trajs_2d.shape[:2]
    if trajs_2d.ndim != 3 or trajs_2d.shape[2] != 2 or visibs.shape != per_point or depths.shape != per_point:
        raise ValueError(
            f"expected trajs_2d (T,N,2), visibs and depths (T,N); got {trajs_2d.shape}, {visibs.shape}, "
            f"{depths.shape}"
        )
    return select_sequences(
        len(trajs_2d), lambda s, n: (trajs_2d[s : s + n], visibs[s : s + n], depths[s : s + n]), cfg
    )
