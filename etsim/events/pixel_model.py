"""The DVS pixel array as a streaming model: linear intensity frames in, timestamped events out.

Per pixel (v2e's front end, ESIM's per-event timing, a real pixel's dead time):

1. lin-log: ``L = ln(255 I)`` above the knee (20 DN), linear below it, continuous at the knee;
2. photoreceptor low-pass ``dlp/dt = (L - lp) / tau``, ``tau = 1 / (2 pi f_c inten01)``, bright pixels
   faster (v2e ``low_pass_filter``), solved exactly for ``L`` interpolated linearly in time between
   frames, and cut into as many linear pieces as keep it within ``filter_tolerance`` of a threshold;
3. the comparator sees ``d = lp - ref`` plus a leak that lowers ``ref`` at a frozen log-normal rate;
   between the nodes of the low-pass, ``d`` is linear in time, so each crossing of ``+C_on`` / ``-C_off``
   gets its own timestamp by linear interpolation (no timestamps shared across the array);
4. after an event the pixel is blind for the refractory period and its reference then resets to the
   signal (``d = 0``), as a real pixel does (wengflow/rpg_esim); with no dead time this is ESIM's
   ``ref += C``;
5. shot noise (Poisson, v2e's intensity dependence and threshold scaling) and hot pixels fire through
   the same refractory logic and reset the reference.

Two implementations of one frame (``passes``), with the same float32 arithmetic:

``"fused"`` (the CPU's default): one compiled pass per block of pixels does the frame check, lin-log,
the low-pass, its bound, the leak, the choice of the pixels that can fire and their per-event walk
(:func:`etsim.events.cpu_kernels.fused_frame`), so each pixel is read and written once per frame.

``"torch"`` (CUDA's, and the CPU's with ``passes="torch"`` or ``ETSIM_PIXEL_PASSES=torch``): the
full-frame work is a short chain of mostly in-place torch operations; only the few pixels that can
fire in a frame (a cheap bound on their signal range) go through the per-event walk, which on the
CPU runs compiled (:func:`etsim.events.cpu_kernels.walk_frame`) and elsewhere vectorised in torch.

Both draw the same random numbers in the same order. The fused pass's ``log`` / ``exp`` are its own,
within about 1 ulp of torch's, so the two give the same events with timestamps to 1 us but for the
rare crossing that a last-bit difference moves further (:mod:`etsim.events.cpu_kernels` says how
rare). Tests keep the paths in step with each other and with the per-pixel reference
(:mod:`etsim.events.reference`).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

import numpy as np
import torch

from etsim.errors import EtsimError
from etsim.events.config import EventConfig
from etsim.events.cpu_kernels import fused_events, linlog_block, pack_events, walk_events
from etsim.events.noise import NoiseSampler, draw_pixel_params, shot_noise_factor
from etsim.events.types import EVENT_DTYPE

#: Full scale of v2e's 8-bit intensity axis, on which its lin-log knee and ``inten01`` are defined.
FULL_SCALE_DN = 255.0
#: Most pieces one frame of one pixel is cut into for the low-pass (a bound on work, reached only by
#: large jumps of intensity through a slow filter).
MAX_SUBSTEPS = 8.0
#: A crossing this close past a frame's end (in fractions of the frame) still belongs to the frame.
CROSSING_TOLERANCE = 1e-6
#: The cheap bounds that choose which pixels go through the exact crossing logic count a threshold as
#: reached within this factor, so that their rounding never drops an event.
NEAR_THRESHOLD = 1.0 - 1e-4
#: The implementations of a frame (see the module's docstring) and the variable that picks one on the CPU.
PASSES = ("fused", "torch")
PASSES_ENV = "ETSIM_PIXEL_PASSES"


def linlog(intensity: torch.Tensor, knee_dn: float) -> torch.Tensor:
    """v2e's lin-log (``lin_log``): ``ln(x)`` above the knee, the line through 0 and the knee below it."""
    x = intensity * FULL_SCALE_DN
    bright = flag(torch.gt, x, knee_dn)  # lerp by a 0 / 1 weight is exact and faster than torch.where
    line = x * (math.log(knee_dn) / knee_dn)
    return torch.lerp(line, x.clamp_(min=knee_dn).log_(), bright, out=line)


def intensity01(intensity: torch.Tensor, knee_dn: float) -> torch.Tensor:
    """v2e's ``rescale_intensity_frame``: ``(I_dn + knee) / (255 + knee)``, the low-pass bandwidth factor."""
    return (intensity * FULL_SCALE_DN).add_(knee_dn).div_(FULL_SCALE_DN + knee_dn)


class EventSimulator:
    """A ``height`` x ``width`` DVS pixel array; :meth:`step` takes one frame and returns its events.

    The first frame only sets the state (no events). Timestamps are integer microseconds of the
    times passed to :meth:`step` (seconds). ``seed`` fixes every random draw, whatever the device.
    ``passes`` picks the implementation (:data:`PASSES`, the module's docstring): by default
    ``"fused"`` on the CPU (``"torch"`` where ``ETSIM_PIXEL_PASSES=torch``), ``"torch"`` elsewhere.
    """

    def __init__(
        self,
        height: int,
        width: int,
        config: EventConfig,
        *,
        seed: int,
        device: str | torch.device = "cpu",
        passes: str | None = None,
    ) -> None:
        self.height, self.width = int(height), int(width)
        self.seed = int(seed)
        self.device = torch.device(device)
        self.passes = frame_passes(passes, self.device)
        self._rng = np.random.default_rng(self.seed)
        self.config = config.for_sequence(self._rng)
        params = draw_pixel_params(self.config, self.height * self.width, self._rng)
        self._noise = NoiseSampler(params, self.config.hot_pixel_rate_hz)
        put = self._tensor
        self._c_on, self._c_off = put(params.pos_thres), put(params.neg_thres)
        self._neg_c_off = -self._c_off
        self._near_on, self._near_off = self._c_on * NEAR_THRESHOLD, -self._c_off * NEAR_THRESHOLD
        self._tolerance = torch.minimum(self._c_on, self._c_off) * self.config.filter_tolerance
        self._leak = put(params.leak_slope)
        self._diff = put(params.initial_diff)
        self._lp = self._log_prev = None  # filtered and raw log intensity of the last frame
        n = self.height * self.width
        # microseconds from the start of the last frame interval until each pixel's dead time ends; the
        # fused pass moves them to the last frame's time (by _shift_us, to at least -1: ready) at its next
        # frame, the torch passes at the end of each (_shift_us stays 0)
        self._ready = torch.full((n,), -1.0, dtype=torch.float32, device=self.device)
        self._shift_us = 0.0
        self._leak_dt: tuple[float, torch.Tensor | None] = (math.nan, None)
        self._t_us: float | None = None
        self._compiled = self.passes == "torch" and compiled_walk(self.device)
        frozen = {  # the per-pixel constants the compiled kernels read, as numpy views
            "tolerance": self._tolerance, "c_on": self._c_on, "neg_c_off": self._neg_c_off,
            "near_on": self._near_on, "near_off": self._near_off,
        }  # fmt: skip
        compiled = self._compiled or self.passes == "fused"
        self._frozen = {k: a.numpy() for k, a in frozen.items()} if compiled else None
        # the fused pass writes each frame's state (lp, log, d, ready) here, then swaps it with the last
        self._spare = tuple(np.empty(n, np.float32) for _ in range(4)) if self.passes == "fused" else None

    def _tensor(self, a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.ascontiguousarray(a), device=self.device)

    @property
    def t(self) -> float | None:
        """Time of the last frame in seconds (None before the first)."""
        return None if self._t_us is None else self._t_us * 1e-6

    # ------------------------------------------------------------------------------------------ step

    def step(self, gray_linear: np.ndarray | torch.Tensor, t: float) -> np.ndarray:
        """Feed the linear-intensity frame (H, W) at time ``t`` s; return the events since the last call."""
        self._check_frame(gray_linear, t)
        if self.passes == "fused":
            return self._step_fused(gray_linear, t)
        x = self._on_device(gray_linear, t)
        t1_us = float(t) * 1e6
        log1 = linlog(x, self.config.linlog_knee_dn)
        if self._t_us is None:
            self._lp, self._log_prev, self._t_us = log1, log1, t1_us
            return np.zeros(0, EVENT_DTYPE)
        t0_us, self._t_us = self._t_us, t1_us
        dt_us = t1_us - t0_us
        dt = dt_us * 1e-6
        frame_taus = None  # frame length / tau
        if self.config.cutoff_hz > 0:
            frame_taus = intensity01(x, self.config.linlog_knee_dn).mul_(
                dt * 2 * math.pi * self.config.cutoff_hz
            )
        path = frame_path(self._lp, self._log_prev, log1, self._leak_over(dt), frame_taus)
        if self._compiled:
            index, t_ev, on = self._walk_compiled(path, dt_us)
        else:
            d_end = (path.lp_end - self._lp).add_(self._diff).add_(path.leak)  # diff + (lp_end - lp) + leak
            index, t_ev, on = self._fire(self._walkers(path, d_end), path, d_end, dt_us)
            self._diff = d_end
        self._lp, self._log_prev = path.lp_end, log1
        index, t_ev, on = self._with_noise(x, t0_us, t1_us, index, t_ev, on)
        self._ready.sub_(dt_us).clamp_(min=-1.0)  # now relative to t1
        return pack_events(index, t_ev, on, t0_us, self.width)

    def _step_fused(self, gray: np.ndarray | torch.Tensor, t: float) -> np.ndarray:
        """:meth:`step` in one compiled pass per block of pixels (:func:`fused_events`), then the noise."""
        if isinstance(gray, torch.Tensor):
            gray = gray.detach().cpu().numpy()
        x = np.ascontiguousarray(gray, dtype=np.float32).reshape(-1)
        t1_us = float(t) * 1e6
        cfg, knee = self.config, np.float32(self.config.linlog_knee_dn)
        slope = np.float32(math.log(cfg.linlog_knee_dn) / cfg.linlog_knee_dn)
        if self._t_us is None:
            log1 = np.empty_like(x)
            if linlog_block(x, knee, slope, np.float32(FULL_SCALE_DN), log1):
                raise bad_intensities(float(np.min(x)), float(np.max(x)), t)
            self._lp, self._log_prev = torch.from_numpy(log1.copy()), torch.from_numpy(log1)
            self._t_us = t1_us
            return np.zeros(0, EVENT_DTYPE)
        t0_us = self._t_us
        dt_us = t1_us - t0_us
        dt = dt_us * 1e-6
        frame = {
            "knee": knee, "slope": slope, "full_scale": np.float32(FULL_SCALE_DN),
            "knee_scale": np.float32(FULL_SCALE_DN + cfg.linlog_knee_dn),
            "taus_scale": np.float32(dt * 2 * math.pi * cfg.cutoff_hz), "dt_s": np.float32(dt),
            "shift_us": np.float32(self._shift_us), "dt_us": dt_us, "t_ref": self._t_ref,
            "one_tol": np.float32(1.0 + CROSSING_TOLERANCE), "max_steps": np.float32(MAX_SUBSTEPS),
            "lowpass": cfg.cutoff_hz > 0,
        }  # fmt: skip
        state = tuple(a.numpy() for a in (self._lp, self._log_prev, self._diff, self._ready))
        events = fused_events(x, state, self._spare, self._leak.numpy(), self._frozen, frame)
        if events is None:
            raise bad_intensities(float(np.min(x)), float(np.max(x)), t)
        self._lp, self._log_prev, self._diff, self._ready = (torch.from_numpy(a) for a in self._spare)
        self._spare, self._t_us, self._shift_us = state, t1_us, dt_us
        index, t_ev, on = self._with_noise(torch.from_numpy(x), t0_us, t1_us, *events)
        return pack_events(index, t_ev, on, t0_us, self.width)

    def _with_noise(
        self, x: torch.Tensor, t0_us: float, t1_us: float, index: np.ndarray, t_ev: np.ndarray, on: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The frame's events (pixel, us from its start, is ON) with its noise events after them."""
        noise = None if self._noise.silent else self._noise_events(x, t0_us, t1_us)
        if noise is None:
            return index, t_ev, on
        return tuple(np.concatenate([a, b]) for a, b in zip((index, t_ev, on), noise, strict=True))

    def _leak_over(self, dt: float) -> torch.Tensor:
        """Each pixel's leak over a frame of ``dt`` seconds, kept while frames come at one rate."""
        if self._leak_dt[0] != dt:
            self._leak_dt = (dt, self._leak * dt)
        return self._leak_dt[1]

    def _check_frame(self, gray: np.ndarray | torch.Tensor, t: float) -> None:
        """Check a frame's shape and time (its values are checked where they are read)."""
        shape = tuple(gray.shape)
        if shape != (self.height, self.width):
            sensor = (self.height, self.width)
            raise EtsimError(f"frame has shape {shape}; the sensor is (height, width) = {sensor}")
        if not math.isfinite(t):
            raise EtsimError(f"frame time must be finite, got {t}")
        if self._t_us is not None and not float(t) * 1e6 > self._t_us:
            raise EtsimError(f"frame times must increase: got t = {t} s after t = {self._t_us * 1e-6} s")

    def _on_device(self, gray: np.ndarray | torch.Tensor, t: float) -> torch.Tensor:
        """The frame as a flat float32 tensor on the device, after checking its values."""
        x = torch.as_tensor(gray).to(device=self.device, dtype=torch.float32).reshape(-1)
        lo, hi = (float(v) for v in torch.aminmax(x))
        if not (lo >= 0.0 and math.isfinite(hi)):
            raise bad_intensities(lo, hi, t)
        return x

    def _walk_compiled(self, path: FramePath, dt_us: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The frame's selection and walk in the compiled CPU kernel; sets ``d`` and the dead time."""
        arrays = {k: None if a is None else a.numpy() for k, a in vars(path).items()}
        diff, ready, index, t_ev, on = walk_events(
            self._lp.numpy(), self._diff.numpy(), self._ready.numpy(), arrays, self._frozen,
            dt_us, self._t_ref, 1.0 + CROSSING_TOLERANCE, MAX_SUBSTEPS,
        )  # fmt: skip
        self._diff, self._ready = torch.from_numpy(diff), torch.from_numpy(ready)
        return index, t_ev, on

    def _walkers(self, path: FramePath, d_end: torch.Tensor) -> torch.Tensor:
        """Indices of the pixels that can cross a threshold this frame or owe a reset, for the walk.

        A cheap superset.

        Two bounds on ``d`` must both reach a threshold: the hull bound (the filtered signal stays
        inside the hull of its start value and the input's two ends) and the chord bound (``d``'s two
        ends widened by the low-pass bulge). On 0 / 1 float flags, ``+`` is or (non-zero) and ``*`` is and.
        """
        lp, diff, on, off = self._lp, self._diff, self._near_on, self._near_off
        up = torch.maximum(path.log0, path.log1).sub_(lp).relu_().add_(diff).add_(path.leak)
        down = torch.minimum(path.log0, path.log1)
        down = torch.sub(diff, torch.sub(lp, down, out=down).relu_(), out=down)
        reach_hi, reach_lo = torch.maximum(diff, d_end), torch.minimum(diff, d_end)
        if path.bulge is not None:
            reach_hi, reach_lo = reach_hi.add_(path.bulge), reach_lo.sub_(path.bulge)
        hull = flag(torch.ge, up, on).add_(flag(torch.le, down, off))  # 0 / 1 / 2: > 0 is or
        chord = flag(torch.ge, reach_hi, on).add_(flag(torch.le, reach_lo, off))
        return torch.nonzero(hull.mul_(chord).add_(flag(torch.gt, self._ready, 0.0))).squeeze(1)

    def _fire(
        self, pixels: torch.Tensor, path: FramePath, d_end: torch.Tensor, dt_us: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Crossings and dead time of the walking ``pixels``, piece by piece; writes back their state.

        Each pixel walks as many linear pieces as its low-pass output needs to be linear within
        ``filter_tolerance``. Sorted by that number, the pixels still walking at piece ``j`` are a
        prefix, and piece ``j`` of all of them goes through :func:`crossings` at once. Returns the
        events as (pixel, microseconds from the frame's start as float32, is ON) on the host.
        """
        if not len(pixels):
            return pixels.cpu().numpy(), np.zeros(0, np.float32), np.zeros(0, bool)
        if path.frame_taus is None:
            steps, still = torch.ones(len(pixels), device=self.device), [len(pixels)]
        else:
            steps = substep_counts(path.bulge[pixels], self._tolerance[pixels])
            order = torch.argsort(steps, descending=True, stable=True)
            pixels, steps = pixels[order], steps[order]
            counts = torch.arange(int(steps[0]), dtype=steps.dtype, device=self.device)
            still = [int(n) for n in torch.searchsorted(-steps, -counts)]
        d, ready, c_on, neg_c_off = (
            a[pixels] for a in (self._diff, self._ready, self._c_on, self._neg_c_off)
        )
        n_many = still[1] if len(still) > 1 else 0
        rises = self._piece_rises(pixels[:n_many], steps[:n_many], still, path) if n_many else [d[:0]]
        rises[0] = torch.cat([rises[0], d_end[pixels[n_many:]] - d[n_many:]])
        span = dt_us / steps
        rho = self._t_ref / span
        out = []
        for j, (n, rise) in enumerate(zip(still, rises, strict=True)):
            row, t_ev, on = crossings(
                d[:n], ready[:n], rise, c_on[:n], neg_c_off[:n], span[:n], rho[:n], j, self._t_ref
            )
            out.append((pixels[row], t_ev, on))
        d_end[pixels] = d
        self._ready[pixels] = ready
        return tuple(torch.cat(cols).cpu().numpy() for cols in zip(*out, strict=True))

    def _piece_rises(
        self, pixels: torch.Tensor, steps: torch.Tensor, still: list[int], path: FramePath
    ) -> list[torch.Tensor]:
        """Rise of ``d`` over piece ``j`` of the pixels cut into several (sorted by count), for each ``j``.

        Most of them have two pieces, with one node inside the frame (``s = 1/2``); the others share a
        node matrix of as many rows as the most pieces. The leak adds evenly.
        """
        terms = [a[pixels] for a in (path.log0, path.delta, path.u0, path.frame_taus, path.leak, path.lp_end)]
        n3 = still[2] if len(still) > 2 else 0  # pixels of three pieces or more
        many = node_rises(steps[:n3], *(a[:n3] for a in terms), len(still))
        log0, delta, u0, taus, leak, end = (a[n3:] for a in terms)
        leak = leak / steps[n3:]
        half = lowpass_at(0.5, log0, delta, u0, taus)
        start = log0 + u0  # lowpass_at at s = 0, to the bit (but the sign of a zero)
        return [
            torch.cat([many[0], half - start + leak]),
            torch.cat([many[1], end - half + leak]),
            *(many[j, :n] for j, n in enumerate(still[2:], 2)),
        ]

    @property
    def _t_ref(self) -> float:
        return float(self.config.refractory_us)

    def _noise_events(
        self, x: torch.Tensor, t0_us: float, t1_us: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Shot-noise and hot-pixel events of this frame that pass thinning and the dead time; they reset.

        None when no candidate was drawn (at v2e's default rates, most frames).
        """
        cand = self._noise.draw(self._rng, t0_us, t1_us)
        if not len(cand.index):
            return None
        inten = intensity01(x[self._tensor(cand.index)], self.config.linlog_knee_dn).cpu().numpy()
        keep = ~cand.shot | (cand.accept < shot_noise_factor(inten))
        order = np.lexsort((cand.t_us, cand.index))
        order = order[keep[order]]
        pixel, t_ev = cand.index[order], cand.t_us[order]
        ready = self._ready[self._tensor(pixel)].cpu().numpy().astype(np.float64)
        t_ev = t_ev - t0_us  # from the frame's start, like the dead time
        fired = fire_in_turn(pixel, t_ev, ready, self._t_ref)
        pixel, t_ev, on = pixel[fired], t_ev[fired], cand.on[order][fired]
        last = np.ones(len(pixel), bool)  # a pixel's latest event sets its dead time
        last[:-1] = pixel[1:] != pixel[:-1]
        self._ready[self._tensor(pixel[last])] = self._tensor((t_ev[last] + self._t_ref).astype(np.float32))
        self._diff[self._tensor(pixel)] = 0.0
        return pixel, t_ev.astype(np.float32), on

    # ------------------------------------------------------------------------------------------ resume

    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything needed to continue this stream exactly after a restart (numpy arrays)."""
        if self._t_us is None:
            raise EtsimError("the simulator has no state before its first frame")
        rng_state = json.dumps(self._rng.bit_generator.state).encode()
        return {
            "lp": self._lp.cpu().numpy().copy(),
            "log_prev": self._log_prev.cpu().numpy().copy(),
            "diff": self._diff.cpu().numpy().copy(),
            "ready": self._ready.sub(self._shift_us).clamp_(min=-1.0).cpu().numpy(),
            "t_us": np.array(self._t_us),
            "rng": np.frombuffer(rng_state, dtype=np.uint8).copy(),
        }

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore a :meth:`state_dict` taken from a simulator built with the same config and seed."""
        self._lp, self._log_prev, self._diff, self._ready = (
            self._tensor(np.array(state[k])) for k in ("lp", "log_prev", "diff", "ready")
        )
        self._t_us, self._shift_us = float(state["t_us"]), 0.0
        self._rng.bit_generator.state = json.loads(bytes(np.asarray(state["rng"], dtype=np.uint8)).decode())


def fire_in_turn(pixel: np.ndarray, t: np.ndarray, ready: np.ndarray, t_ref: float) -> np.ndarray:
    """Which candidate events fire, given as (pixel, time) sorted by pixel then time.

    A candidate fires when its pixel is past its dead time (``ready``, then the last firing + ``t_ref``);
    each pass of the loop fires the first live candidate of every pixel, so it runs as many times as
    the most events one pixel fires, not once per candidate.
    """
    fired = np.zeros(len(t), bool)
    bound = ready.copy()
    rest = np.arange(len(t))
    while len(rest):
        rest = rest[t[rest] >= bound[rest]]  # the dead time only grows: these can never fire
        if not len(rest):
            break
        first = np.r_[True, pixel[rest][1:] != pixel[rest][:-1]]
        fired[rest[first]] = True
        group = np.cumsum(first) - 1
        bound[rest[~first]] = t[rest[first]][group[~first]] + t_ref
        rest = rest[~first]
    return fired


@dataclass(frozen=True)
class FramePath:
    """One frame's signal per pixel, as flat arrays over the sensor.

    The raw log intensity at both ends, the leak over the frame and the filtered log intensity at its
    end; with the low-pass, also the terms of its solution (:func:`lowpass_at`) and the bound of its
    bulge (:func:`curve_bound`).
    """

    log0: torch.Tensor
    log1: torch.Tensor
    leak: torch.Tensor
    lp_end: torch.Tensor
    frame_taus: torch.Tensor | None = None  # frame length / tau
    delta: torch.Tensor | None = None  # log1 - log0
    u0: torch.Tensor | None = None  # lp0 - log0
    bulge: torch.Tensor | None = None


def frame_path(
    lp0: torch.Tensor,
    log0: torch.Tensor,
    log1: torch.Tensor,
    leak: torch.Tensor,
    frame_taus: torch.Tensor | None,
) -> FramePath:
    """The :class:`FramePath` of a frame from filtered ``lp0`` and raw ``log0`` to raw ``log1``."""
    if frame_taus is None:
        return FramePath(log0, log1, leak, log1)
    delta, u0 = log1 - log0, lp0 - log0
    lp_end = lowpass_at(1.0, log0, delta, u0, frame_taus)
    return FramePath(log0, log1, leak, lp_end, frame_taus, delta, u0, curve_bound(delta, u0, frame_taus))


def lowpass_at(
    s: float | torch.Tensor,
    log0: torch.Tensor,
    delta: torch.Tensor,
    u0: torch.Tensor,
    frame_taus: torch.Tensor,
) -> torch.Tensor:
    """The low-pass output at fraction ``s`` of a frame whose input ramps linearly from ``log0`` by ``delta``.

    The exact solution of ``dlp/dt = (L - lp) / tau`` for ``L(s) = L0 + D s`` with ``E`` = frame length /
    ``tau``: ``lp(s) = L(s) + u0 exp(-E s) + D expm1(-E s) / E``, ``u0 = lp0 - L0``. Stable for any frame
    length (v2e's forward Euler is not above ``E = 1``); expm1 keeps small ``E`` exact. In place after
    the first products, with the operations in that order (``E (-s)`` is ``(-E) s`` to the bit).
    """
    decay = torch.mul(frame_taus, -s)
    curve = torch.expm1(decay).mul_(delta).div_(frame_taus)
    return torch.mul(delta, s).add_(log0).add_(decay.exp_().mul_(u0)).add_(curve)


def node_rises(
    steps: torch.Tensor,
    log0: torch.Tensor,
    delta: torch.Tensor,
    u0: torch.Tensor,
    frame_taus: torch.Tensor,
    leak: torch.Tensor,
    lp_end: torch.Tensor,
    n_max: int,
) -> torch.Tensor:
    """Rise of ``d`` over each piece (piece, pixel) of a frame cut into ``steps`` pieces (at most ``n_max``).

    The nodes are the exact low-pass output at ``k / steps`` of the frame, the ends exactly its start
    and ``lp_end``, with ``k`` capped at ``steps`` (rows past a pixel's last piece are never read); the
    leak adds evenly.
    """
    k = torch.minimum(torch.arange(n_max + 1, dtype=steps.dtype, device=steps.device)[:, None], steps)
    nodes = lowpass_at(k / steps, log0, delta, u0, frame_taus)
    nodes[0] = log0 + u0
    nodes = torch.where(k == steps, lp_end, nodes)
    return torch.diff(nodes, 1, 0) + leak / steps


def curve_bound(delta: torch.Tensor, u0: torch.Tensor, frame_taus: torch.Tensor) -> torch.Tensor:
    """How far the low-pass output can stray from the chord between its values at the frame's ends.

    Its curved part ``c exp(-E s)`` (:func:`lowpass_at`, ``c = u0 + D / E``) has ``|f''| <= |c| E^2``,
    and a function strays from its chord over [0, 1] by at most ``max |f''| / 8``.
    """
    return (delta / frame_taus).add_(u0).abs_().mul_(frame_taus.square()).mul_(0.125)


def substep_counts(bulge: torch.Tensor, tolerance: torch.Tensor) -> torch.Tensor:
    """Pieces per frame so that the low-pass output strays at most ``tolerance`` from them (float).

    A chord over a piece of length ``h`` strays ``h^2`` times the whole frame's bound
    (:func:`curve_bound`), so ``m = ceil(sqrt(bulge / tolerance))``. In steady motion the output lags
    its input by a constant: no bulge, one piece is exact.
    """
    return torch.clip(torch.ceil(torch.sqrt(bulge / tolerance)), 1.0, MAX_SUBSTEPS)


def crossings(
    d: torch.Tensor,
    ready: torch.Tensor,
    rise: torch.Tensor,
    c_on: torch.Tensor,
    neg_c_off: torch.Tensor,
    span: torch.Tensor,
    rho: torch.Tensor,
    piece: int,
    t_ref: float,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Events of pixels whose ``d = signal - reference`` rises linearly by ``rise`` over one piece of time.

    Times are microseconds from the frame's start: the piece is the ``piece``-th of length ``span``, the
    dead time ends at ``ready``. A pixel still blind at the piece's start resets ``d`` to 0 at ``ready``.
    From then on the first crossing of ``+c_on`` (``rise > 0``) or ``-c_off`` (``neg_c_off``) fires;
    each event blinds the pixel for ``t_ref`` (``rho = t_ref / span``) and resets ``d`` to 0 at its end,
    so events follow every ``rho + C / |rise|`` (fractions of the span below). Updates ``d`` and
    ``ready`` in place and returns (row, time, is ON) per event.
    """
    start = span * piece
    rel = (ready - start) / span  # where the dead time ends, in fractions of the piece
    tau_s = torch.clip(rel, 0.0, 1.0)
    d_s = d * (rel <= 0)  # a reset inside the piece starts d from 0
    on = rise > 0
    level = c_on * on + neg_c_off * ~on  # the threshold ahead, signed like the rise (where(), exactly)
    tau1 = tau_s + torch.clip((level - d_s) / rise, 0.0, None)
    period = rho + level / rise
    rows = torch.nonzero((rel <= 1.0) & (tau1 <= 1.0 + CROSSING_TOLERANCE) & (rise != 0)).squeeze(1)
    tau1, period, span_r = tau1[rows], period[rows], span[rows]
    n_rows = torch.floor((1.0 + CROSSING_TOLERANCE - tau1) / period) + 1.0
    first = start[rows] + tau1 * span_r
    every = period * span_r
    ready[rows] = first + (n_rows - 1.0) * every + t_ref
    n = torch.zeros_like(d)
    n[rows] = n_rows
    d[:] = (d_s + rise * (1.0 - tau_s) - n * (level + rise * rho)) * (ready <= start + span)
    on = on[rows]
    if not len(rows) or float(n_rows.max()) == 1.0:
        return rows, first, on
    rep, j = spread(n_rows)
    return rows[rep], first[rep] + j * every[rep], on[rep]


def spread(counts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """For ``counts`` (whole numbers as floats) of events per row: each event's row and number in it."""
    counts = counts.long()
    rep = torch.repeat_interleave(counts)
    return rep, torch.arange(len(rep), device=counts.device) - (torch.cumsum(counts, 0) - counts)[rep]


def flag(compare, a: torch.Tensor, b: torch.Tensor | float) -> torch.Tensor:
    """``compare(a, b)`` (``torch.ge``, ``torch.le``, ...) as 1.0 / 0.0 in ``a``'s dtype and shape.

    Comparisons that write floats run several times faster on the CPU than ones that write bools, and
    float flags combine by arithmetic (``*`` is and; ``+`` is or, read as non-zero) with no cast.
    """
    return compare(a, b, out=torch.empty_like(a))


def compiled_walk(device: torch.device) -> bool:
    """Whether the torch passes' walk runs in the compiled kernel (:func:`walk_frame`): on the CPU."""
    return device.type == "cpu"


def frame_passes(passes: str | None, device: torch.device) -> str:
    """The implementation of a frame (:data:`PASSES`) asked for, or the device's default; checked."""
    where = "passes"
    if passes is None and device.type == "cpu":
        passes, where = os.environ.get(PASSES_ENV, "fused"), PASSES_ENV
    if passes is None:
        return "torch"
    if passes not in PASSES:
        raise EtsimError(f"{where} must be one of {', '.join(PASSES)}, got {passes!r}")
    if passes == "fused" and device.type != "cpu":
        raise EtsimError(f"the fused pixel pass runs on the CPU only, not on {device}; use passes='torch'")
    return passes


def bad_intensities(lo: float, hi: float, t: float) -> EtsimError:
    """The error for the frame at ``t`` whose intensities (from ``lo`` to ``hi``) are not finite and >= 0."""
    return EtsimError(
        f"frame at t = {t} s: intensities must be finite and >= 0 (linear), got min {lo}, max {hi}"
    )
