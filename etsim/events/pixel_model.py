"""The DVS pixel array as a streaming torch model: linear intensity frames in, timestamped events out.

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

Everything is vectorised over pixels; only the few pixels that can fire in a frame (a cheap bound on
their signal range) go through the per-event path.
"""

from __future__ import annotations

import json
import math

import numpy as np
import torch

from etsim.errors import EtsimError
from etsim.events.config import EventConfig
from etsim.events.noise import NoiseSampler, draw_pixel_params, shot_noise_factor
from etsim.events.types import EVENT_DTYPE

#: Full scale of v2e's 8-bit intensity axis, on which its lin-log knee and ``inten01`` are defined.
FULL_SCALE_DN = 255.0
#: Most pieces one frame of one pixel is cut into for the low-pass (a bound on work, reached only by
#: large jumps of intensity through a slow filter).
MAX_SUBSTEPS = 8.0
#: A crossing this close past a frame's end (in fractions of the frame) still belongs to the frame.
CROSSING_TOLERANCE = 1e-6


def linlog(intensity: torch.Tensor, knee_dn: float) -> torch.Tensor:
    """v2e's lin-log (``lin_log``): ``ln(x)`` above the knee, the line through 0 and the knee below it."""
    x = intensity * FULL_SCALE_DN
    return torch.where(x > knee_dn, torch.log(torch.clamp(x, min=knee_dn)), x * (math.log(knee_dn) / knee_dn))


def intensity01(intensity: torch.Tensor, knee_dn: float) -> torch.Tensor:
    """v2e's ``rescale_intensity_frame``: ``(I_dn + knee) / (255 + knee)``, the low-pass bandwidth factor."""
    return (intensity * FULL_SCALE_DN + knee_dn) / (FULL_SCALE_DN + knee_dn)


class EventSimulator:
    """A ``height`` x ``width`` DVS pixel array; :meth:`step` takes one frame and returns its events.

    The first frame only sets the state (no events). Timestamps are integer microseconds of the
    times passed to :meth:`step` (seconds). ``seed`` fixes every random draw, whatever the device.
    """

    def __init__(
        self, height: int, width: int, config: EventConfig, *, seed: int, device: str | torch.device = "cpu"
    ) -> None:
        self.height, self.width = int(height), int(width)
        self.seed = int(seed)
        self.device = torch.device(device)
        self._rng = np.random.default_rng(self.seed)
        self.config = config.for_sequence(self._rng)
        params = draw_pixel_params(self.config, self.height * self.width, self._rng)
        self._noise = NoiseSampler(params, self.config.hot_pixel_rate_hz)
        put = self._tensor
        self._c_on, self._c_off = put(params.pos_thres), put(params.neg_thres)
        self._leak = put(params.leak_slope)
        self._diff = put(params.initial_diff)
        self._lp = self._log_prev = None  # filtered and raw log intensity of the last frame
        n = self.height * self.width
        # microseconds from the last frame's time until each pixel's dead time ends (<= 0: it is ready)
        self._ready = torch.full((n,), -1.0, dtype=torch.float32, device=self.device)
        self._t_us: float | None = None

    def _tensor(self, a: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.ascontiguousarray(a), device=self.device)

    @property
    def t(self) -> float | None:
        """Time of the last frame in seconds (None before the first)."""
        return None if self._t_us is None else self._t_us * 1e-6

    # ------------------------------------------------------------------------------------------ step

    def step(self, gray_linear: np.ndarray | torch.Tensor, t: float) -> np.ndarray:
        """Feed the linear-intensity frame (H, W) at time ``t`` s; return the events since the last call."""
        x = self._check(gray_linear, t)
        t1_us = float(t) * 1e6
        log1 = linlog(x, self.config.linlog_knee_dn)
        if self._t_us is None:
            self._lp, self._log_prev, self._t_us = log1, log1, t1_us
            return np.zeros(0, EVENT_DTYPE)
        t0_us, self._t_us = self._t_us, t1_us
        dt = (t1_us - t0_us) * 1e-6
        inten = intensity01(x, self.config.linlog_knee_dn)
        if self.config.cutoff_hz > 0:
            frame_taus = inten * (dt * 2 * math.pi * self.config.cutoff_hz)  # frame length / tau
            lp_end = lowpass_at(1.0, self._lp, self._log_prev, log1, frame_taus)
        else:
            frame_taus, lp_end = None, log1
        leak = self._leak * dt
        d_end = self._diff + (lp_end - self._lp) + leak
        active = self._may_fire(log1, leak)
        index, t_ev, on = self._fire(active, log1, frame_taus, leak, d_end, t1_us - t0_us)
        self._lp, self._log_prev, self._diff = lp_end, log1, d_end
        if not self._noise.silent:
            noise = self._noise_events(inten, t0_us, t1_us)
            index, t_ev, on = (torch.cat([a, b]) for a, b in zip((index, t_ev, on), noise, strict=True))
        self._ready = torch.clamp(self._ready - (t1_us - t0_us), min=-1.0)  # now relative to t1
        return self._pack(index, t_ev, on, t0_us)

    def _check(self, gray: np.ndarray | torch.Tensor, t: float) -> torch.Tensor:
        """The frame as a flat float32 tensor on the device, after checking shape, values and time."""
        x = torch.as_tensor(gray)
        if tuple(x.shape) != (self.height, self.width):
            raise EtsimError(
                f"frame has shape {tuple(x.shape)}; the sensor is (height, width) = {self.height, self.width}"
            )
        if not math.isfinite(t):
            raise EtsimError(f"frame time must be finite, got {t}")
        if self._t_us is not None and not float(t) * 1e6 > self._t_us:
            raise EtsimError(f"frame times must increase: got t = {t} s after t = {self._t_us * 1e-6} s")
        x = x.to(device=self.device, dtype=torch.float32).reshape(-1)
        lo, hi = (float(v) for v in torch.aminmax(x))
        if not (lo >= 0.0 and math.isfinite(hi)):
            raise EtsimError(
                f"frame at t = {t} s: intensities must be finite and >= 0 (linear), got min {lo}, max {hi}"
            )
        return x

    def _may_fire(self, log1: torch.Tensor, leak: torch.Tensor) -> torch.Tensor:
        """Indices of pixels that can cross a threshold this frame or owe a reset (a cheap superset).

        The filtered signal stays inside the hull of its start value and the input's two ends.
        """
        hi = torch.maximum(self._log_prev, log1)
        lo = torch.minimum(self._log_prev, log1)
        up = self._diff + torch.relu(hi - self._lp) + leak
        down = self._diff - torch.relu(self._lp - lo)
        margin = 1.0 - 1e-4
        mask = (up >= self._c_on * margin) | (down <= -self._c_off * margin) | (self._ready > 0)
        return nonzero(mask)

    def _fire(
        self,
        active: torch.Tensor,
        log1: torch.Tensor,
        frame_taus: torch.Tensor | None,
        leak: torch.Tensor,
        d_end: torch.Tensor,
        dt_us: float,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Crossings and dead time of the ``active`` pixels, piece by piece; writes back their state.

        Only pixels whose free path (no events) crosses a threshold, or that owe a reset, walk their
        pieces: as many as their low-pass output needs to be linear within ``filter_tolerance``.
        Event times come back in microseconds from the frame's start (float32).
        """
        dev = self.device
        out = [(active[:0], torch.zeros(0, device=dev), active[:0].bool())]
        if not active.numel():
            return out[0]
        lp0, d0 = self._lp[active], self._diff[active]
        free_end = d_end[active]
        c_on, c_off = self._c_on[active], self._c_off[active]
        reach_hi, reach_lo = torch.maximum(d0, free_end), torch.minimum(d0, free_end)
        if frame_taus is not None:  # a filtered path can bulge past its ends: widen by the bulge bound
            bulge = curve_bound(lp0, self._log_prev[active], log1[active], frame_taus[active])
            reach_hi, reach_lo = reach_hi + bulge, reach_lo - bulge
        margin = 1.0 - 1e-4
        hit = (reach_hi >= c_on * margin) | (reach_lo <= -c_off * margin) | (self._ready[active] > 0)
        walk = nonzero(hit)
        pixels = active[walk]
        if frame_taus is None:
            steps = torch.ones(len(walk), device=dev)
        else:
            tolerance = torch.minimum(c_on[walk], c_off[walk]) * self.config.filter_tolerance
            steps = substep_counts(bulge[walk], tolerance)
        one = nonzero(steps == 1)
        if len(one):  # one linear piece: all of them need the event logic, once
            w, p = walk[one], pixels[one]
            full = torch.full((len(one),), float(dt_us), device=dev)
            d_new, ready_new, (row, t_ev, on) = crossings(
                d0[w], self._ready[p], free_end[w] - d0[w], c_on[w], c_off[w], full * 0, full, self._t_ref
            )
            d_end[p], self._ready[p] = d_new, ready_new
            out.append((p[row], t_ev, on))
        many = nonzero(steps > 1)
        if len(many):
            out.extend(
                self._walk_pieces(
                    walk[many], pixels[many], steps[many], lp0, d0, log1, frame_taus, leak, d_end, dt_us
                )
            )
        return tuple(torch.cat(cols) for cols in zip(*out, strict=True))

    def _walk_pieces(
        self,
        walk: torch.Tensor,
        pixels: torch.Tensor,
        steps: torch.Tensor,
        lp0: torch.Tensor,
        d0: torch.Tensor,
        log1: torch.Tensor,
        frame_taus: torch.Tensor,
        leak: torch.Tensor,
        d_end: torch.Tensor,
        dt_us: float,
    ) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
        """Pixels cut into several pieces walk them in turn; per piece, only those that can fire are run."""
        dev = self.device
        order = torch.argsort(steps, descending=True, stable=True)  # still walking at piece j: a prefix
        walk, pixels, steps = walk[order], pixels[order], steps[order]
        n_max = int(steps[0])
        k = torch.minimum(torch.arange(n_max + 1, device=dev, dtype=steps.dtype)[:, None], steps)
        nodes = lowpass_at(k / steps, lp0[walk], self._log_prev[pixels], log1[pixels], frame_taus[pixels])
        rise = torch.diff(nodes, dim=0) + torch.where(k[1:] > k[:-1], leak[pixels] / steps, 0.0)
        d, ready = d0[walk], self._ready[pixels]
        c_on, c_off, span = self._c_on[pixels], self._c_off[pixels], dt_us / steps
        fixed = torch.stack([c_on, c_off, span])  # gathered together: one index op instead of three
        still = torch.searchsorted(-steps, -torch.arange(n_max, device=dev, dtype=steps.dtype))  # steps > j
        margin = 1.0 - 1e-4
        out = []
        for j, n in enumerate(still.tolist()):
            r = rise[j, :n]
            free = d[:n] + r
            sel = nonzero(
                (ready[:n] > j * span[:n]) | (free >= c_on[:n] * margin) | (free <= -c_off[:n] * margin)
            )
            d_j, ready_j, r = d[sel], ready[sel], r[sel]
            c_on_j, c_off_j, span_j = fixed[:, sel]
            d[:n] = free
            d[sel], ready[sel], (row, t_ev, on) = crossings(
                d_j, ready_j, r, c_on_j, c_off_j, j * span_j, span_j, self._t_ref
            )
            out.append((pixels[sel[row]], t_ev, on))
        d_end[pixels] = d
        self._ready[pixels] = ready
        return out

    @property
    def _t_ref(self) -> float:
        return float(self.config.refractory_us)

    def _noise_events(
        self, inten: torch.Tensor, t0_us: float, t1_us: float
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Shot-noise and hot-pixel events of this frame that pass thinning and the dead time; they reset."""
        cand = self._noise.draw(self._rng, t0_us, t1_us)
        keep = ~cand.shot | (cand.accept < shot_noise_factor(inten[self._tensor(cand.index)].cpu().numpy()))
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
        return self._tensor(pixel), self._tensor(t_ev.astype(np.float32)), self._tensor(on)

    def _pack(self, index: torch.Tensor, t_ev: torch.Tensor, on: torch.Tensor, t0_us: float) -> np.ndarray:
        """Sort by time (stable: a pixel's events keep their order) into the structured event array.

        ``t_ev`` are microseconds from ``t0_us``; timestamps round to whole microseconds.
        """
        t_int = torch.floor(t_ev.double() + (t0_us + 0.5)).to(torch.int64)
        if self.device.type == "cpu":
            t_np = t_int.numpy()
            order = stable_time_order(t_np)
            t_np, index, on = t_np[order], index.numpy()[order], on.numpy()[order]
        else:
            t_int, order = torch.sort(t_int, stable=True)
            t_np, index, on = t_int.cpu().numpy(), index[order].cpu().numpy(), on[order].cpu().numpy()
        out = np.empty(len(t_np), dtype=EVENT_DTYPE)
        out["x"], out["y"] = index % self.width, index // self.width
        out["t"], out["p"] = t_np, on
        return out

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
            "ready": self._ready.cpu().numpy().copy(),
            "t_us": np.array(self._t_us),
            "rng": np.frombuffer(rng_state, dtype=np.uint8).copy(),
        }

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore a :meth:`state_dict` taken from a simulator built with the same config and seed."""
        self._lp, self._log_prev, self._diff, self._ready = (
            self._tensor(np.array(state[k])) for k in ("lp", "log_prev", "diff", "ready")
        )
        self._t_us = float(state["t_us"])
        self._rng.bit_generator.state = json.loads(bytes(np.asarray(state["rng"], dtype=np.uint8)).decode())


def stable_time_order(t: np.ndarray) -> np.ndarray:
    """The stable argsort of int64 microsecond times, by LSD radix on 16-bit digits (numpy's radix sort).

    One frame's events span a short time, so one or two 16-bit passes replace a comparison sort that
    costs ten times more.
    """
    if len(t) == 0:
        return np.zeros(0, np.int64)
    rel = t - t.min()
    span = int(rel.max())
    if span >= 1 << 32:
        return np.argsort(t, kind="stable")
    order = np.argsort((rel & 0xFFFF).astype(np.uint16), kind="stable")
    if span >= 1 << 16:
        order = order[np.argsort((rel[order] >> 16).astype(np.uint16), kind="stable")]
    return order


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


def lowpass_at(
    s: float | torch.Tensor,
    lp0: torch.Tensor,
    log0: torch.Tensor,
    log1: torch.Tensor,
    frame_taus: torch.Tensor,
) -> torch.Tensor:
    """The low-pass output at fraction ``s`` of a frame whose input ramps linearly from ``log0`` to ``log1``.

    The exact solution of ``dlp/dt = (L - lp) / tau`` for ``L(s) = L0 + D s`` with ``E`` = frame length /
    ``tau``: ``lp(s) = L(s) + u0 exp(-E s) + D expm1(-E s) / E``, ``u0 = lp0 - L0``. Stable for any frame
    length (v2e's forward Euler is not above ``E = 1``); expm1 keeps small ``E`` exact.
    """
    decay = -frame_taus * s
    delta = log1 - log0
    return log0 + delta * s + (lp0 - log0) * torch.exp(decay) + delta * torch.expm1(decay) / frame_taus


def curve_bound(
    lp0: torch.Tensor, log0: torch.Tensor, log1: torch.Tensor, frame_taus: torch.Tensor
) -> torch.Tensor:
    """How far the low-pass output can stray from the chord between its values at the frame's ends.

    Its curved part ``c exp(-E s)`` (:func:`lowpass_at`, ``c = u0 + D / E``) has ``|f''| <= |c| E^2``,
    and a function strays from its chord over [0, 1] by at most ``max |f''| / 8``.
    """
    c = (lp0 - log0) + (log1 - log0) / frame_taus
    return c.abs() * frame_taus.square() * 0.125


def substep_counts(bulge: torch.Tensor, tolerance: torch.Tensor) -> torch.Tensor:
    """Pieces per frame so that the low-pass output strays at most ``tolerance`` from them (float).

    A chord over a piece of length ``h`` strays ``h^2`` times the whole frame's bound
    (:func:`curve_bound`), so ``m = ceil(sqrt(bulge / tolerance))``. In steady motion the output lags
    its input by a constant: no bulge, one piece is exact.
    """
    return torch.clamp(torch.ceil(torch.sqrt(bulge / tolerance)), 1.0, MAX_SUBSTEPS)


def crossings(
    d: torch.Tensor,
    ready: torch.Tensor,
    rise: torch.Tensor,
    c_on: torch.Tensor,
    c_off: torch.Tensor,
    start: torch.Tensor,
    span: torch.Tensor,
    t_ref: float,
) -> tuple[torch.Tensor, torch.Tensor, tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """Events of pixels whose ``d = signal - reference`` rises linearly by ``rise`` over one piece of time.

    Times are microseconds from the frame's start: the piece is ``[start, start + span]``, the dead
    time ends at ``ready``. A pixel still blind at ``start`` resets ``d`` to 0 at ``ready``. From then
    on the first crossing of ``+c_on`` (``rise > 0``) or ``-c_off`` fires; each event blinds the pixel
    for ``t_ref`` and resets ``d`` to 0 at its end, so events follow every ``t_ref + C / |rise|``
    (fractions of the span below). Returns the new ``d`` and ``ready`` and (row, time, is ON) per event.
    """
    rel = (ready - start) / span  # where the dead time ends, in fractions of the piece
    tau_s = torch.clamp(rel, 0.0, 1.0)
    d_s = d * (rel <= 0)  # a reset inside the piece starts d from 0
    on = rise > 0
    level = torch.where(on, c_on, -c_off)  # the threshold ahead, signed like the rise
    tau1 = tau_s + torch.clamp((level - d_s) / rise, min=0.0)
    rho = t_ref / span
    period = rho + level / rise
    rows = nonzero((rel <= 1.0) & (tau1 <= 1.0 + CROSSING_TOLERANCE) & (rise != 0))
    n_rows = torch.floor((1.0 + CROSSING_TOLERANCE - tau1[rows]) / period[rows]) + 1.0
    n = torch.zeros_like(d).index_put_((rows,), n_rows)
    first = start[rows] + tau1[rows] * span[rows]
    every = period[rows] * span[rows]
    ready_new = ready.index_put((rows,), first + (n_rows - 1.0) * every + t_ref)
    d_new = (d_s + rise * (1.0 - tau_s) - n * (level + rise * rho)) * (ready_new <= start + span)
    counts = n_rows.long()
    if not len(rows) or int(counts.max()) == 1:
        return d_new, ready_new, (rows, first, on[rows])
    rep = torch.repeat_interleave(counts)  # event -> its row in ``rows``
    j = torch.arange(len(rep), device=d.device) - (torch.cumsum(counts, 0) - counts)[rep]
    return d_new, ready_new, (rows[rep], first[rep] + j * every[rep], on[rows][rep])


def nonzero(mask: torch.Tensor) -> torch.Tensor:
    """Indices of the true entries of a 1-D mask (numpy's is several times faster on the CPU)."""
    if mask.device.type == "cpu":
        return torch.from_numpy(np.flatnonzero(mask.numpy()))
    return torch.nonzero(mask).squeeze(1)
