"""Frozen per-pixel mismatch and per-frame noise draws, shared by the torch pixel model and its reference.

All randomness of the pixel model comes from one ``numpy.random.Generator`` drawn in a fixed order, so
CPU and CUDA runs, and the scalar reference, see the same numbers for the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etsim.events.config import EventConfig

#: v2e's shot-noise rate multiplier at full intensity (``generate_shot_noise``): dark pixels are noisier.
SHOT_NOISE_BRIGHT_FACTOR = 0.25


@dataclass(frozen=True)
class PixelParams:
    """Per-pixel constants of a sensor, flattened in row-major order (index = y * width + x)."""

    pos_thres: np.ndarray  # (N,) float32 ON threshold
    neg_thres: np.ndarray  # (N,) float32 OFF threshold
    leak_slope: np.ndarray  # (N,) float32 growth of (signal - reference) per second from leak
    initial_diff: np.ndarray  # (N,) float32 signal - reference at the first frame
    shot_rate_on: np.ndarray  # (N,) float64 ON shot-noise rate in the dark, Hz
    shot_rate_off: np.ndarray  # (N,) float64 OFF shot-noise rate in the dark, Hz
    hot_pixels: np.ndarray  # (H,) int64 indices of hot pixels


def draw_pixel_params(config: EventConfig, n_pixels: int, rng: np.random.Generator) -> PixelParams:
    """Draw the frozen mismatch of ``n_pixels`` pixels (v2e ``_init``): thresholds, leak rates, references."""
    pos = np.maximum(0.01, rng.normal(config.pos_thres, config.sigma_thres, n_pixels)).astype(np.float32)
    neg = np.maximum(0.01, rng.normal(config.neg_thres, config.sigma_thres, n_pixels)).astype(np.float32)
    leak_rate = config.leak_rate_hz * 10.0 ** (config.leak_rate_cov_decades * rng.standard_normal(n_pixels))
    if config.random_initial_reference:
        initial = (rng.random(n_pixels) * (pos + neg) - neg).astype(np.float32)
    else:
        initial = np.zeros(n_pixels, np.float32)
    half_rate = 0.5 * config.shot_noise_rate_hz
    n_hot = round(config.hot_pixel_fraction * n_pixels)
    hot = np.sort(rng.choice(n_pixels, size=n_hot, replace=False)) if n_hot else np.zeros(0, np.int64)
    return PixelParams(
        pos_thres=pos,
        neg_thres=neg,
        leak_slope=(leak_rate * pos).astype(np.float32),
        initial_diff=initial,
        shot_rate_on=half_rate * config.pos_thres / pos.astype(np.float64),
        shot_rate_off=half_rate * config.neg_thres / neg.astype(np.float64),
        hot_pixels=hot.astype(np.int64),
    )


@dataclass(frozen=True)
class NoiseCandidates:
    """Candidate noise events of one frame interval, before thinning by intensity and refractoriness."""

    index: np.ndarray  # (K,) int64 pixel
    t_us: np.ndarray  # (K,) float64 time
    on: np.ndarray  # (K,) bool polarity
    accept: np.ndarray  # (K,) float64 U(0,1) to compare with the pixel's relative rate (1 for hot pixels)
    shot: np.ndarray  # (K,) bool: shot noise (thinned by intensity) rather than a hot pixel


class NoiseSampler:
    """Poisson arrivals of shot noise (at each pixel's dark rate, thinned later) and of hot-pixel events.

    Drawing counts for the whole array and then pixels by rate costs O(events), not O(pixels), per frame.
    """

    def __init__(self, params: PixelParams, hot_rate_hz: float) -> None:
        self._cum_on = np.cumsum(params.shot_rate_on)
        self._cum_off = np.cumsum(params.shot_rate_off)
        self._hot = params.hot_pixels
        self._hot_total = hot_rate_hz * len(params.hot_pixels)

    @property
    def silent(self) -> bool:
        """True when no noise event can ever be drawn."""
        return self._cum_on[-1] == 0 and self._cum_off[-1] == 0 and self._hot_total == 0

    def draw(self, rng: np.random.Generator, t0_us: float, t1_us: float) -> NoiseCandidates:
        """Candidates in ``[t0_us, t1_us)``: ON shot, OFF shot, then hot-pixel arrivals, in that order."""
        dt = (t1_us - t0_us) * 1e-6
        parts = []
        for cum, on in ((self._cum_on, True), (self._cum_off, False)):
            k = rng.poisson(cum[-1] * dt) if cum[-1] > 0 else 0
            index = np.searchsorted(cum, rng.random(k) * cum[-1], side="right")
            parts.append((np.minimum(index, len(cum) - 1), np.full(k, on), rng.random(k), np.ones(k, bool)))
        k = rng.poisson(self._hot_total * dt) if self._hot_total > 0 else 0
        hot = self._hot[rng.integers(0, len(self._hot), k)] if k else np.zeros(0, np.int64)
        parts.append((hot, np.ones(k, bool), np.zeros(k), np.zeros(k, bool)))
        index, on, accept, shot = (np.concatenate(cols) for cols in zip(*parts, strict=True))
        t = t0_us + rng.random(len(index)) * (t1_us - t0_us)
        return NoiseCandidates(index=index.astype(np.int64), t_us=t, on=on, accept=accept, shot=shot)


def shot_noise_factor(inten01: np.ndarray) -> np.ndarray:
    """Relative shot-noise rate at an intensity (v2e: 1 in the dark, 0.25 at full scale, linear between)."""
    return 1.0 + (SHOT_NOISE_BRIGHT_FACTOR - 1.0) * np.minimum(inten01, 1.0)
