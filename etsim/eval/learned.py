"""E-TraMamba as a streaming :class:`~etsim.eval.trackers.PointTracker`: sliding windows over the steps.

Window ``k`` covers steps ``[k s, k s + w)`` (``w`` the model's window, ``s = w / 2`` its stride); the
model runs when a window's last step arrives, and also on the partial window ``[0, s)`` so the first
refinement comes ``s`` steps after the queries, not ``w`` (with the model config's ``warmup``, also on
``[0, 2), [0, 4), ...`` before it: :func:`~etsim.train.windows.window_ending_at`). A window's known
steps start from the previous window's refined estimates, its new ones from a cubic-spline
extrapolation of them (scipy), as the paper's inference does; the queries' own step stays at the
queries. ``step`` returns, for the current step, the refined estimate when a window ends there and the
extrapolation otherwise; :meth:`LearnedTracker.track` runs a whole sequence offline through the same
code and returns every step's estimate from the last window that covered it (the sequence's tail
included).
"""

from __future__ import annotations

import numpy as np
import torch

from etsim.data.torch_dataset import normalize_depth
from etsim.errors import EtsimError
from etsim.eval.baselines import bilinear, epipolar_disparity, event_image
from etsim.eval.trackers import Sensor, TrackStep, check_image, check_queries, check_step_time
from etsim.events.representations import DEFAULT_REPRESENTATION, events_from_sbt, represent
from etsim.events.types import to_us
from etsim.models.etramamba import ETraMamba, WindowInputs
from etsim.train.windows import extrapolation_weights, window_ending_at

#: Where a tracker's refined steps take their depth from (``LearnedTracker(depth_from=...)``), per mode: the
#: model's own estimate, or the sensor read at the model's refined pixel (the depth map; the stereo match).
DEPTH_SOURCES = {"mono_depth": ("model", "map"), "stereo": ("model", "match")}

#: The stereo match of the queries and of ``depth_from="match"``: patch side (px) and least NCC score, as
#: klt+stereo's (:class:`~etsim.eval.baselines.StereoMatching`).
MATCH_PATCH, MATCH_MIN_SCORE = 21, 0.5

#: Disparity assumed for queries the initial stereo match misses when no query matched: a point 2 m away.
FALLBACK_DEPTH_M = 2.0


class BlockPool:
    """Blocks of released :class:`StepBuffer` s, handed to the next buffer of the same shape.

    A block above glibc's mmap threshold (32 MiB; a small_mono tracker's event buffer is 130 MB at 346 x
    260) is mapped fresh for each new buffer, and each of its pages faults in on first write. The E-TraMamba
    agent starts a tracker per re-detection: without a pool a 2 s episode in `office` takes 200,000 page
    faults and 0.36 s of copying steps in, with one pool for the agent's trackers 0.07 s.
    """

    def __init__(self) -> None:
        self._free: dict[tuple, list[torch.Tensor]] = {}
        #: Blocks made so far (the others were released ones handed on).
        self.allocated = 0

    def take(self, shape: tuple[int, ...], like: torch.Tensor) -> torch.Tensor:
        """An uninitialised block of ``shape`` with ``like``'s dtype and device: a released one if any."""
        free = self._free.get((tuple(shape), like.dtype, like.device))
        if free:
            return free.pop()
        self.allocated += 1
        return like.new_empty(shape)

    def give(self, block: torch.Tensor) -> None:
        """Keep ``block`` for a later :meth:`take`; its owner no longer reads it."""
        self._free.setdefault((tuple(block.shape), block.dtype, block.device), []).append(block)


class StepBuffer:
    """Per-step tensors of one shape in one block, so that the steps of a window are a view of it.

    It holds ``capacity`` steps; appending to a full buffer first moves its last ``keep`` steps to the
    front: one copy of ``keep`` steps per ``capacity - keep`` appended, where stacking each window copied
    the whole window every stride (a small_mono window's left events are 43 MB at 346 x 260). With a
    ``pool`` the block comes from it and goes back to it on :meth:`release`.
    """

    def __init__(self, keep: int, capacity: int, pool: BlockPool | None = None):
        if capacity < 2 * keep:
            raise EtsimError(f"StepBuffer: capacity {capacity} must be at least twice keep {keep}")
        self.keep, self.capacity, self.pool = keep, capacity, pool
        self._data: torch.Tensor | None = None
        self._first = 0  # the step in slot 0
        self._count = 0  # steps appended

    def __len__(self) -> int:
        return self._count

    def append(self, x: torch.Tensor) -> None:
        """Add the next step's tensor (copied in)."""
        if self._data is None:
            shape = (self.capacity, *x.shape)
            self._data = self.pool.take(shape, x) if self.pool is not None else x.new_empty(shape)
        slot = self._count - self._first
        if slot == self.capacity:  # the moved steps and their new slots do not overlap (capacity >= 2 keep)
            self._data[: self.keep] = self._data[slot - self.keep : slot]
            self._first, slot = self._count - self.keep, self.keep
        self._data[slot] = x
        self._count += 1

    def window(self, lo: int, hi: int) -> torch.Tensor:
        """Steps ``[lo, hi)`` (T, ...) as a view; they must be among the last ``keep`` kept."""
        if not self._first <= lo < hi <= self._count:
            raise EtsimError(
                f"StepBuffer: steps [{lo}, {hi}) are not held (held [{self._first}, {self._count}))"
            )
        return self._data[lo - self._first : hi - self._first]

    def release(self) -> None:
        """Give the block back to the pool (if any) and hold no step."""
        if self._data is not None and self.pool is not None:
            self.pool.give(self._data)
        self._data, self._first, self._count = None, 0, 0


class LearnedTracker:
    """The streaming E-TraMamba tracker (mono+depth or stereo, per the model's config)."""

    def __init__(
        self,
        model: ETraMamba,
        name: str = "etramamba",
        device: str | torch.device = "cpu",
        depth_from: str = "model",
        pool: BlockPool | None = None,
    ):
        """Wrap ``model`` (put in eval mode on ``device``); ``depth_from`` picks where 3D comes from.

        Mono+depth: a refined step's depth is the model's (``"model"``) or the step's depth map at its
        refined pixel (``"map"``, as KLT+depth does); an unrefined step always reads the map. Stereo: the
        model's disparity (``"model"``), or at a refined step the NCC match of the step's left and right
        event images at its refined pixel (``"match"``, as klt+stereo does), the model's disparity where
        the match fails; unrefined steps keep the extrapolation of the model's either way (the two
        event images and the match cost about 10 ms a step at 346 x 260, so a stream makes them only
        for the steps a window refines). ``pool``: where the step buffers' blocks come from and go
        back to on :meth:`close` (shared by trackers that come and go, as the agent's groups).
        """
        self.model, self.name = model.eval(), name
        self.cfg = model.cfg
        if depth_from not in DEPTH_SOURCES[self.cfg.mode]:
            raise EtsimError(
                f"{name}: depth_from must be one of {DEPTH_SOURCES[self.cfg.mode]} for a {self.cfg.mode} "
                f"model, got {depth_from!r}"
            )
        self.depth_from = depth_from
        self.device = torch.device(device)
        self.model.to(self.device)
        self.window, self.stride = self.cfg.window, self.cfg.window // 2
        self._sensor: Sensor | None = None
        self._t: float | None = None
        self._pool = pool
        self._frames = self._aux = None

    def init(
        self,
        queries_xy: np.ndarray,
        ref_gray: np.ndarray,
        t0: float,
        sensor: Sensor,
        *,
        depth: np.ndarray | None = None,
        events: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Start at ``t0`` with the queries; needs ``depth`` (mono+depth) or both event windows (stereo)."""
        if not isinstance(sensor, Sensor):
            raise EtsimError(f"{self.name}: sensor must be a Sensor, got {type(sensor).__name__}")
        q = check_queries(queries_xy, sensor)
        gray = check_image("ref_gray", ref_gray, sensor).astype(np.float32)
        if events is None:
            raise EtsimError(f"{self.name}: init needs the events of the window that ends at t0")
        if self.cfg.stereo:
            if sensor.baseline is None or events_right is None:
                raise EtsimError(f"{self.name}: the stereo model needs Sensor.baseline and events_right")
        elif depth is None:
            raise EtsimError(f"{self.name}: the mono+depth model needs a depth map at every step")
        self.close()  # a tracker started again gives its old buffers back first
        self._sensor, self._t = sensor, float(t0)
        self._q, self._gray = q, gray
        self._times, self._raw = [float(t0)], [(events, events_right)]
        # per step, apart so that a window of each is contiguous (the patch sampler reads it in place):
        # the left event channels (C, H, W) and the normalised depth (1, H, W) or right events
        self._frames = StepBuffer(self.window, 3 * self.window, self._pool)
        self._aux = StepBuffer(self.window, 3 * self.window, self._pool)
        self._depths = [self._depth(depth)] if not self.cfg.stereo else []
        self._pairs = [(events, events_right)] if self.depth_from == "match" else []  # each step's, as given
        n = len(q)
        self._xy = [q.copy()]  # per step: the latest estimate (N, 2)
        self._z = [self._initial_disparity(events, events_right) if self.cfg.stereo else np.full(n, np.nan)]
        self._logit = [np.zeros(n)]
        self._refined = 0  # steps [0, refined) hold refined estimates
        return self._state(0)

    def close(self) -> None:
        """End the stream: the step buffers go back to the pool; ``step`` needs a new ``init``."""
        for buffer in (self._frames, self._aux):
            if buffer is not None:
                buffer.release()
        self._frames = self._aux = None
        self._t = None

    @property
    def refined(self) -> bool:
        """Whether a window has run, so ``step`` returns the model's estimates (or their extrapolation).

        With the model config's ``warmup`` from the first step on, else from step w/2 - 1.
        """
        return self._refined > 0

    @property
    def fresh(self) -> bool:
        """Whether a window ended at the latest step: ``step`` returned the model's estimate of it.

        Otherwise it returned an extrapolation, up to ``w/2`` steps of motion ahead of the evidence.
        """
        return self._refined == len(self._times)

    def step(
        self,
        events: np.ndarray,
        t: float,
        *,
        depth: np.ndarray | None = None,
        events_right: np.ndarray | None = None,
    ) -> TrackStep:
        """Add one step; refine when a window ends here; return this step's estimate.

        ``events`` / ``events_right``: the step's events (EVENT_DTYPE), or already their
        ``DEFAULT_REPRESENTATION`` (C, H, W) float array, as the EventVO env observes them.
        """
        t = check_step_time(self.name, self._t, t)
        if self.cfg.stereo and events_right is None:
            raise EtsimError(f"{self.name}: step() needs events_right (stereo model)")
        if not self.cfg.stereo:
            if depth is None:
                raise EtsimError(f"{self.name}: step() needs the depth map (mono+depth model)")
            self._depths.append(self._depth(depth))
        if self.depth_from == "match":
            self._pairs.append((events, events_right))
        self._t = t
        self._times.append(t)
        self._raw.append((events, events_right))
        k = len(self._times) - 1
        self._extend(k)
        if (win := window_ending_at(k + 1, self.window, self.cfg.warmup)) is not None:
            self._run(win.lo, win.hi)
        return self._state(k)

    def track(
        self,
        queries_xy: np.ndarray,
        ref_gray: np.ndarray,
        timestamps: np.ndarray,
        events: list[np.ndarray],
        sensor: Sensor,
        *,
        depths: np.ndarray | None = None,
        events_right: list[np.ndarray] | None = None,
    ) -> dict[str, np.ndarray]:
        """Offline over a sequence (arguments as in :func:`~etsim.eval.trackers.run_tracker`); all refined."""
        T = len(timestamps)
        right = (lambda k: events_right[k]) if events_right is not None else (lambda k: None)
        dmap = (lambda k: depths[k]) if depths is not None else (lambda k: None)
        self.init(
            queries_xy,
            ref_gray,
            float(timestamps[0]),
            sensor,
            depth=dmap(0),
            events=events[0],
            events_right=right(0),
        )
        for k in range(1, T):
            self.step(events[k], float(timestamps[k]), depth=dmap(k), events_right=right(k))
        if self._refined < T:  # the tail after the last full window
            self._run(max(0, T - self.window), T)
        if self.depth_from == "map":  # the stream kept a window's maps: each final pixel reads its step's
            self._depths = [self._depth(depths[k]) for k in range(T)]
        if self.depth_from == "match":  # and a window's events
            self._pairs = [(events[k], events_right[k]) for k in range(T)]
        states = [self._state(k) for k in range(T)]
        out = {"xy": np.stack([s.xy for s in states]), "confidence": np.stack([s.confidence for s in states])}
        for key in ("depth", "disparity", "xyz_cam"):
            if getattr(states[0], key) is not None:
                out[key] = np.stack([getattr(s, key) for s in states])
        return out

    # -- internals ---------------------------------------------------------------------------------

    def _depth(self, depth: np.ndarray) -> np.ndarray:
        """A validated depth map (H, W) in metres."""
        return check_image("depth", depth, self._sensor).astype(np.float32)

    def _event_images(self, events: np.ndarray, events_right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The step's left and right :func:`event_image` (uint8), from event arrays or SBT-Max tensors.

        An SBT-Max tensor goes back to its events over a nominal window: an event image counts events,
        whatever their times.
        """
        images = []
        for ev in (events, events_right):
            raw = ev if ev.dtype.names is not None else events_from_sbt(ev, 0, 1 << 16)
            images.append(event_image(raw, self._sensor))
        return images[0], images[1]

    def _match(self, events: np.ndarray, events_right: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Disparity (N,) of ``xy`` by NCC along the rows of one step's event images; NaN where none."""
        left, right = (im.astype(np.float32) for im in self._event_images(events, events_right))
        d = epipolar_disparity(left, right, xy, MATCH_PATCH, int(self.cfg.disparity_max_px), MATCH_MIN_SCORE)
        return np.where(d > 0, d, np.nan)

    def _initial_disparity(self, events: np.ndarray, events_right: np.ndarray) -> np.ndarray:
        """Disparities of the queries by NCC on the event images at t0; misses take the others' median."""
        s = self._sensor
        d = self._match(events, events_right, self._q)
        ok = np.isfinite(d)
        fallback = float(np.median(d[ok])) if ok.any() else s.K[0, 0] * s.baseline / FALLBACK_DEPTH_M
        return np.where(ok, d, fallback)

    def _extend(self, k: int) -> None:
        """Initial estimates of new step ``k``: the refined ones extrapolated in time (constant before)."""
        if self._refined == 0:
            xy, z = self._xy[-1], self._z[-1]
        else:
            lo = max(0, self._refined - self.stride)
            # by time (an agent's stride may change); xy and z share the weights of step k
            E = extrapolation_weights(self._refined - lo, k - lo + 1, self._times[lo : k + 1])
            xy = np.tensordot(E, np.stack(self._xy[lo : self._refined]), axes=(1, 0))[-1]
            z = np.tensordot(E, np.stack(self._z[lo : self._refined])[..., None], axes=(1, 0))[-1, :, 0]
        self._xy.append(xy)
        self._z.append(z)
        self._logit.append(self._logit[-1].copy())

    def _channels(self, k: int) -> None:
        """Build the model inputs of every step up to ``k`` (step 0's window reuses step 1's length)."""
        while len(self._frames) <= k:
            j = len(self._frames)
            t = np.asarray(self._times)
            t1 = to_us(t[j])
            t0 = to_us(t[j - 1]) if j > 0 else 2 * to_us(t[0]) - to_us(t[1]) if len(t) > 1 else t1 - 1
            left, right = self._raw[j]
            self._frames.append(self._represent("events", left, t0, t1))
            if self.cfg.stereo:
                self._aux.append(self._represent("events_right", right, t0, t1))
            else:
                self._aux.append(torch.from_numpy(normalize_depth(self._depths[j]))[None])
            self._raw[j] = (None, None)  # the raw events are no longer needed

    def _represent(self, name: str, events: np.ndarray, t0: int, t1: int) -> torch.Tensor:
        """The model's event channels (C, H, W) of a step: built from raw events, or given as such."""
        s, C = self._sensor, self.cfg.event_channels
        if events.dtype.names is None:  # already the representation (the env's observation)
            if events.shape != (C, s.height, s.width):
                raise EtsimError(
                    f"{self.name}: {name} as a representation must be ({C}, {s.height}, {s.width}), "
                    f"got {events.shape}"
                )
            return torch.as_tensor(events, dtype=torch.float32)
        ev = represent(DEFAULT_REPRESENTATION, events, int(t0), int(t1), s.height, s.width, C // 2)
        return torch.from_numpy(ev)

    @torch.no_grad()
    def _run(self, lo: int, hi: int) -> None:
        """Refine steps ``[lo, hi)`` with one model call and store the results."""
        self._channels(hi - 1)
        s, dev = self._sensor, self.device
        events = self._frames.window(lo, hi)[None].to(dev)
        aux = self._aux.window(lo, hi)[None].to(dev)
        K = torch.as_tensor(s.K, dtype=torch.float32, device=dev)[None]
        inp = WindowInputs(
            events=events,
            depth=None if self.cfg.stereo else aux,
            ref_gray=torch.from_numpy(self._gray)[None, None].to(dev),
            queries=torch.as_tensor(self._q, dtype=torch.float32, device=dev)[None],
            xy=torch.as_tensor(np.stack(self._xy[lo:hi]), dtype=torch.float32, device=dev)[None],
            intrinsics=K,
            confidence=torch.as_tensor(np.stack(self._logit[lo:hi]), dtype=torch.float32, device=dev)[None],
        )
        if self.cfg.stereo:
            inp.events_right = aux
            inp.disparity = torch.as_tensor(np.stack(self._z[lo:hi]), dtype=torch.float32, device=dev)[None]
            inp.baseline = torch.tensor([s.baseline], dtype=torch.float32, device=dev)
        pred = self.model(inp)[-1]
        xy = pred.xy[0].double().cpu().numpy()
        if lo == 0:  # the queries are exact at their own step
            xy[0] = self._q
        z = (pred.disparity if self.cfg.stereo else pred.depth)[0].double().cpu().numpy()
        logit = pred.confidence[0].double().cpu().numpy()
        for i, k in enumerate(range(lo, hi)):
            self._xy[k], self._z[k], self._logit[k] = xy[i], z[i], logit[i]
        self._refined = hi
        kept = self._pairs if self.cfg.stereo else self._depths  # refined steps no longer read their
        for j in range(min(len(kept), max(0, hi - self.window))):  # map or events: a long stream keeps
            kept[j] = None  # only a window's (the tail's included)

    def _state(self, k: int) -> TrackStep:
        """The TrackStep of step ``k`` from the stored estimates."""
        s = self._sensor
        xy, z = self._xy[k], self._z[k]
        conf = 1.0 / (1.0 + np.exp(-self._logit[k]))
        if self.cfg.stereo:
            disparity = z
            if self.depth_from == "match" and k < self._refined:
                matched = self._match(*self._pairs[k], xy)
                disparity = np.where(np.isfinite(matched), matched, z)
            depth = s.K[0, 0] * s.baseline / np.maximum(disparity, 0.5)
        else:
            disparity = None
            inside = np.clip(xy, 0, [s.width - 1, s.height - 1])  # the map read at the nearest pixel inside
            depth = (
                z
                if k < self._refined and self.depth_from == "model"
                else np.clip(bilinear(self._depths[k], inside), *self.cfg.depth_range_m)
            )
        x = (xy[:, 0] - s.K[0, 2]) / s.K[0, 0] * depth
        y = (xy[:, 1] - s.K[1, 2]) / s.K[1, 1] * depth
        return TrackStep(
            xy=xy.copy(),
            confidence=conf,
            depth=depth,
            disparity=disparity,
            xyz_cam=np.stack([x, y, depth], axis=1),
        )
