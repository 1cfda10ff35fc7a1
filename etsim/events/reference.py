"""The pixel model of :mod:`etsim.events.pixel_model` written pixel by pixel and event by event.

It shares only the random draws (:mod:`etsim.events.noise`) with the torch model, so for the same seed
both must give the same events. It is the oracle of the tests and the baseline of
``benchmarks/events.py``; at about 1 s per 346 x 260 frame it is not meant for real work.
"""

from __future__ import annotations

import math

import numpy as np

from etsim.events.config import EventConfig
from etsim.events.noise import NoiseSampler, draw_pixel_params, shot_noise_factor
from etsim.events.pixel_model import CROSSING_TOLERANCE, FULL_SCALE_DN, MAX_SUBSTEPS
from etsim.events.types import EVENT_DTYPE


class ReferenceSimulator:
    """Same constructor and :meth:`step` as :class:`~etsim.events.pixel_model.EventSimulator`, in float64."""

    def __init__(self, height: int, width: int, config: EventConfig, *, seed: int) -> None:
        self.height, self.width = height, width
        self._rng = np.random.default_rng(seed)
        self.config = config.for_sequence(self._rng)
        n = height * width
        params = draw_pixel_params(self.config, n, self._rng)
        self._noise = NoiseSampler(params, self.config.hot_pixel_rate_hz)
        self._c_on, self._c_off = params.pos_thres.astype(float), params.neg_thres.astype(float)
        self._leak = params.leak_slope.astype(float)
        self._diff = params.initial_diff.astype(float)
        self._t_ready = np.full(n, -math.inf)
        self._lp = self._log = np.zeros(n)
        self._t_us: float | None = None

    def _linlog(self, x: float) -> float:
        knee, v = self.config.linlog_knee_dn, x * FULL_SCALE_DN
        return math.log(v) if v > knee else v * math.log(knee) / knee

    def step(self, gray: np.ndarray, t: float) -> np.ndarray:
        """Feed one frame; return its events (sorted by time, ties in pixel order)."""
        cfg, t_ref = self.config, float(self.config.refractory_us)
        x = np.asarray(gray, dtype=np.float32).astype(float).ravel()
        log1 = np.array([self._linlog(v) for v in x])
        t1 = t * 1e6
        if self._t_us is None:
            self._lp, self._log, self._t_us = log1.copy(), log1, t1
            return np.zeros(0, EVENT_DTYPE)
        t0, self._t_us = self._t_us, t1
        dt = (t1 - t0) * 1e-6
        inten = (x * FULL_SCALE_DN + cfg.linlog_knee_dn) / (FULL_SCALE_DN + cfg.linlog_knee_dn)
        frame_taus = inten * dt * 2 * math.pi * cfg.cutoff_hz
        events: list[tuple[int, float, bool]] = []
        for i in range(len(x)):
            lp0, log0, big_e = self._lp[i], self._log[i], frame_taus[i]
            delta = log1[i] - log0
            if cfg.cutoff_hz > 0:
                curved = abs(lp0 - log0 + delta / big_e)
                tol = cfg.filter_tolerance * min(self._c_on[i], self._c_off[i])
                substeps = min(max(1, math.ceil(big_e * math.sqrt(curved / (8 * tol)))), int(MAX_SUBSTEPS))
            else:
                substeps = 1
            span = (t1 - t0) / substeps
            lp, d = lp0, self._diff[i]
            for k in range(1, substeps + 1):
                if cfg.cutoff_hz > 0:  # the exact response to the linearly interpolated input
                    s = k / substeps
                    new = (
                        log0
                        + delta * s
                        + (lp0 - log0) * math.exp(-big_e * s)
                        + delta * math.expm1(-big_e * s) / big_e
                    )
                else:
                    new = log1[i]
                rise = new - lp + self._leak[i] * dt / substeps
                d = self._segment(i, d, rise, t0 + (k - 1) * span, span, t_ref, events)
                lp = new
            self._lp[i], self._diff[i] = lp, d
        self._log = log1
        if not self._noise.silent:
            self._noise_events(inten, t0, t1, t_ref, events)
        events.sort(key=lambda e: math.floor(e[1] + 0.5))
        out = np.empty(len(events), EVENT_DTYPE)
        for j, (i, te, on) in enumerate(events):
            out[j] = (i % self.width, i // self.width, math.floor(te + 0.5), on)
        return out

    def _segment(
        self, i: int, d: float, rise: float, ta: float, span: float, t_ref: float, events: list
    ) -> float:
        """Walk pixel ``i`` through one linear piece of its signal; return ``d`` at the piece's end."""
        tb = ta + span
        if self._t_ready[i] > tb:  # blind all along: the reset is still to come
            return 0.0
        now = ta
        if self._t_ready[i] > ta:  # the reference resets at the end of the dead time
            now, d = self._t_ready[i], 0.0
        slope = rise / span
        while slope != 0:
            level = self._c_on[i] if slope > 0 else -self._c_off[i]
            te = now + max((level - d) / slope, 0.0)
            if te > tb + CROSSING_TOLERANCE * span:
                break
            events.append((i, te, slope > 0))
            self._t_ready[i] = te + t_ref
            if self._t_ready[i] > tb:
                return 0.0
            now, d = self._t_ready[i], 0.0
        return d + slope * (tb - now)

    def _noise_events(self, inten: np.ndarray, t0: float, t1: float, t_ref: float, events: list) -> None:
        """Shot noise and hot pixels, in time order: thinned, outside the dead time; each one resets."""
        cand = self._noise.draw(self._rng, t0, t1)
        for j in np.argsort(cand.t_us, kind="stable"):
            i = int(cand.index[j])
            if cand.shot[j] and not cand.accept[j] < shot_noise_factor(inten[i]):
                continue
            if cand.t_us[j] < self._t_ready[i]:
                continue
            events.append((i, float(cand.t_us[j]), bool(cand.on[j])))
            self._t_ready[i], self._diff[i] = cand.t_us[j] + t_ref, 0.0
