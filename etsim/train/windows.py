"""Training windows: sequences of an EvD split cached in memory, cut into the tracker's sliding windows.

Each item is one window of one sequence, with ``points`` of its points (drawn without replacement while
there are enough, in a random order) and the initial estimates the streaming tracker
(``etsim.eval.learned``) would give the model there. Its two kinds of window:

- the first window ``[0, w/2)`` (or, with the model's ``warmup``, ``[0, 2)``) the tracker refines first:
  every step starts at the query;
- every later window of the schedule (:func:`window_schedule`): its known steps come from a previous
  window (the truth plus ``init_noise_px`` of noise), the new ones are extrapolation of them by a
  smoothing cubic spline (:func:`extrapolate_half`), as the tracker initialises each new half-window.

Windows of one length batch together (:class:`LengthBatches`). :class:`TrainSequences` holds whole
sequences instead, for unrolled training through the tracker's schedule (:func:`window_schedule`,
:mod:`etsim.train.unroll`), where each window starts from the model's own earlier estimates.

Augmentations, and why: point subsets and orders (points have no order, and the spatial scans must not
learn one); random init noise (the previous window is never exact); for mono+depth a horizontal flip of
the whole window (events, depth, template, positions, intrinsics and 3D points), which doubles the motion
directions seen. Two options, off by default (tried on the shipped mono model and not kept:
docs/experiments.md): ``transpose``, for mono+depth a whole batch with x and y swapped
(:func:`transpose_batch`), since the generated scenes move the image almost only sideways (small's
training tracks: median 2.8 px per step along x, 0.4 along y) and a model trained on them follows
vertical motion a step late; ``flip_vertical``, in either mode, the whole window upside down, since only
the horizontal flip makes the data symmetric and a model trained on it can drift along its own -y,
whichever image axis it tracks. Stereo is neither flipped left-right nor transposed: a
flipped rectified pair has its right camera on the left, a transposed one its baseline along the
columns; upside down it stays rectified. A third, off by default, for stereo: ``disparity_shift_px``,
the right view moved sideways by whole pixels, so that a disparity is not told by where in the image or
in which scene a point is (:func:`_shift_disparity`).
Every random draw comes from ``numpy.random.default_rng((seed, epoch, index))`` (the transpose coin from
``(seed, step)``), so an epoch's items do not depend on the worker, the rank or on a resume in the middle
of the epoch.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass

import numpy as np
import torch
from scipy.interpolate import make_smoothing_spline
from tqdm import tqdm

from etsim.data.torch_dataset import EvdDataset
from etsim.errors import EtsimError
from etsim.events.representations import merge_sbt_max

#: Item keys that are per-window tensors (the rest are per-sequence constants).
WINDOW_KEYS = ("events", "events_right", "depth", "trajs_2d", "trajs_3d_cam", "visibs", "disparity")


#: Smoothing of the extrapolating spline (``make_smoothing_spline``'s lam, steps^3). Measured on the
#: ``small`` dataset's training tracks, 6 known steps +/- 1 px noise extrapolated 6 steps: mean error
#: 2.6 px at lam 10, 3.6 px at lam 1, 65 px for an interpolating cubic spline, 11 px for no motion.
SPLINE_LAM = 10.0


@functools.cache
def extrapolation_operator(known: int, total: int) -> np.ndarray:
    """The (total - known, known) matrix taking known positions to the extrapolated ones, steps evenly spaced.

    The smoothing cubic spline is linear in the data for a fixed lam, so the operator is the spline of
    each unit vector; past the last knot it continues linearly with its end slope (a natural spline's
    extension). With fewer than 5 steps, too few for the spline, it is the least-squares line (the
    spline's limit for large lam).
    """
    return _spline_operator(np.arange(known, dtype=np.float64), np.arange(known, total, dtype=np.float64))


def _spline_operator(t: np.ndarray, future: np.ndarray) -> np.ndarray:
    """:func:`extrapolation_operator` for known steps at abscissae ``t`` and new ones at ``future``."""
    known = len(t)
    if known < 5:
        A = np.stack([t, np.ones_like(t)], axis=1)
        return np.stack([future, np.ones_like(future)], axis=1) @ np.linalg.pinv(A)
    spline = make_smoothing_spline(t, np.eye(known), lam=SPLINE_LAM)  # the unit vectors' splines at once
    return spline(t[-1])[None, :] + spline.derivative()(t[-1])[None, :] * (future - t[-1])[:, None]


def extrapolate_half(known: np.ndarray, total: int, times: np.ndarray | None = None) -> np.ndarray:
    """Positions (total, ...) whose first ``len(known)`` steps are ``known``, the rest extrapolated.

    The extrapolation is a smoothing cubic spline (scipy ``make_smoothing_spline``, lam
    :data:`SPLINE_LAM`) through the known steps, continued linearly; one known step repeats. ``times``
    (total,), the steps' times: where they are not evenly spaced (an agent that changes its stride), the
    spline runs on them in units of the known steps' mean spacing, so that a new step half as long as
    the known ones moves half as far.
    """
    k = len(known)
    if k >= total:
        return known[:total].copy()
    return np.concatenate([known, np.tensordot(extrapolation_weights(k, total, times), known, axes=(1, 0))])


def extrapolation_weights(known: int, total: int, times: np.ndarray | None = None) -> np.ndarray:
    """The (total - known, known) operator of :func:`extrapolate_half` (``known < total``).

    Several arrays of the same steps share one (the tracker's positions and depths). One known step
    repeats: a column of ones.
    """
    if known == 1:
        return np.ones((total - 1, 1))
    if times is None or _evenly_spaced(times, total):
        return extrapolation_operator(known, total)
    t = np.asarray(times, dtype=np.float64)
    u = (t - t[0]) * ((known - 1) / (t[known - 1] - t[0]))
    return _spline_operator(u[:known], u[known:])


def _evenly_spaced(times: np.ndarray, total: int) -> bool:
    """Whether ``total`` step times are evenly spaced (to float rounding); a wrong count is an error."""
    dt = np.diff(np.asarray(times, dtype=np.float64))
    if dt.size != total - 1:
        raise EtsimError(f"extrapolate_half: {total} steps need {total} times, got {dt.size + 1}")
    return bool(np.allclose(dt, dt[0], rtol=1e-6, atol=0.0))


@dataclass(frozen=True)
class Window:
    """One refinement of the streaming tracker: steps ``[lo, hi)``, of which ``[lo, known)`` hold estimates.

    The steps ``[known, hi)`` are new: they start from the extrapolation of ``[max(0, known - w/2), known)``.
    """

    lo: int
    known: int
    hi: int


def _first_ends(window: int, warmup: bool) -> list[int]:
    """Where the windows ``[0, n)`` before the first full one end: the stride (``warmup``: every 2 steps)."""
    stride = window // 2
    return sorted(set(range(2, stride + 1, 2) if warmup else ()) | {stride})


def window_ending_at(n: int, window: int, warmup: bool = False) -> Window | None:
    """The window the tracker refines once ``n`` steps (``0 .. n-1``) are in, or None.

    First the partial window ``[0, w/2)``, preceded with ``warmup`` by ``[0, 2), [0, 4), ...``, so no new
    step starts more than 2 steps of motion from an estimate (a window started at the queries alone
    must find points that moved up to w/2 steps' worth). Then the sliding windows ``[k w/2, k w/2 + w)``.
    """
    stride, ends = window // 2, _first_ends(window, warmup)
    if n in ends:
        i = ends.index(n)
        return Window(0, ends[i - 1] if i else 0, n)
    if n >= window and (n - window) % stride == 0:
        return Window(n - window, n - stride, n)
    return None


def window_schedule(steps: int, window: int, warmup: bool = False) -> list[Window]:
    """Every window the streaming tracker refines over a sequence of ``steps`` steps, in order."""
    return [w for n in range(1, steps + 1) if (w := window_ending_at(n, window, warmup)) is not None]


@dataclass(frozen=True)
class WindowSpec:
    """How items are cut: window length, points per window, init noise, which augmentations."""

    window: int = 12
    points: int = 16
    init_noise_px: float = 1.0
    disparity_noise_px: float = 1.0
    flip: bool = True
    warmup: bool = False  # the model config's: which windows the tracker's schedule has
    flip_vertical: bool = False
    disparity_shift_px: int = 0


def cache_sequences(
    root: str | os.PathLike, split: str, stereo: bool, scenes: set[str] | None, progress: bool
) -> list[dict[str, torch.Tensor]]:
    """The :class:`EvdDataset` items of ``split`` (only ``scenes``, if given), events as float16."""
    ds = EvdDataset(root, split, cameras="stereo" if stereo else "left")
    keep = [i for i, sid in enumerate(ds.ids) if scenes is None or sid.split("/")[0] in scenes]
    if not keep:
        raise EtsimError(f"{root}: no sequences of split {split!r} in scenes {sorted(scenes or [])}")
    sequences = []
    for i in tqdm(keep, desc=f"caching {split} sequences", disable=not progress):
        item = ds[i]
        for key in ("events", "events_right"):
            if key in item:
                item[key] = item[key].half()
        sequences.append(item)
    ds.close()
    return sequences


class _CachedSequences(torch.utils.data.Dataset):
    """The cached sequences of ``split`` and what both item kinds share: epoch, points, slicing, flip."""

    def __init__(
        self,
        root: str | os.PathLike,
        split: str,
        spec: WindowSpec,
        stereo: bool,
        scenes: set[str] | None,
        seed: int,
        augment: bool,
        progress: bool,
    ):
        self.spec, self.stereo, self.seed, self.augment = spec, stereo, seed, augment
        self.epoch = 0
        self.sequences = cache_sequences(root, split, stereo, scenes, progress)
        self.index: list[tuple[int, ...]] = []  # (sequence, first step, length, ...) for LengthBatches

    def set_epoch(self, epoch: int) -> None:
        """Draw this epoch's augmentations (call before iterating, in every process)."""
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.index)

    def _rng(self, i: int) -> np.random.Generator:
        """Item ``i``'s random draws of this epoch."""
        return np.random.default_rng((self.seed, self.epoch, i))

    def _points(self, n_all: int, rng: np.random.Generator) -> torch.Tensor:
        """``spec.points`` of ``n_all`` points, without replacement while there are enough, shuffled."""
        n = self.spec.points
        return torch.from_numpy(
            rng.permutation(n_all)[:n] if n_all >= n else rng.choice(n_all, n, replace=True)
        )

    def _slice(self, seq: dict[str, torch.Tensor], sl: slice, pts: torch.Tensor) -> dict[str, torch.Tensor]:
        """Steps ``sl`` of sequence ``seq`` for points ``pts``: sensor data and targets, no estimates.

        With a step ``s`` > 1 in ``sl`` each step's events are merged with those of the ``s - 1`` before
        (:func:`_merged_steps`), not sliced.
        """

        def events(key: str) -> torch.Tensor:
            return seq[key][sl].float() if (sl.step or 1) == 1 else _merged_steps(seq[key], sl)

        out = {
            "events": events("events"),
            "ref_gray": seq["ref_gray"],
            "queries": seq["trajs_2d"][0][pts],
            "intrinsics": seq["intrinsics"][sl.start],
            "trajs_2d": seq["trajs_2d"][sl][:, pts],
            "trajs_3d_cam": seq["trajs_3d_cam"][sl][:, pts],
            "visibs": seq["visibs"][sl][:, pts],
        }
        if self.stereo:
            out["events_right"] = events("events_right")
            out["baseline"] = seq["baseline"]
            out["disparity"] = seq["disparity"][sl][:, pts]
        else:
            out["depth"] = seq["depth"][sl]
        return out

    def _augmented(self, item: dict[str, torch.Tensor], rng: np.random.Generator) -> dict[str, torch.Tensor]:
        """``item`` when augmenting, flipped with probability 1/2 each way, its disparities maybe shifted.

        Left-right for mono+depth (``flip``), upside down in either mode (``flip_vertical``); for stereo
        with ``disparity_shift_px`` k, every disparity moved by a whole number of pixels drawn uniformly
        from ``[-k, k]``, bounded below so that no visible one falls under 1 px (:func:`_shift_disparity`).
        """
        if self.augment and not self.stereo and self.spec.flip and rng.random() < 0.5:
            item = _mirror(item, 0)
        if self.augment and self.spec.flip_vertical and rng.random() < 0.5:
            item = _mirror(item, 1)
        k = self.spec.disparity_shift_px
        if self.augment and self.stereo and k:
            seen = item["disparity"][item["visibs"].bool() & item["disparity"].isfinite()]
            lowest = max(-k, math.ceil(1.0 - float(seen.min()))) if seen.numel() else 0
            item = _shift_disparity(item, int(rng.integers(lowest, k + 1)))  # lowest <= 1 <= k
        return item


class TrainWindows(_CachedSequences):
    """All windows (stride w/2) of the sequences of ``split`` (optionally a subset of scenes), cached.

    ``scenes`` keeps only sequences whose scene is in the set. ``stereo`` reads the right camera. Events
    are cached as float16 (the representations lie in [0, 1]).
    """

    def __init__(
        self,
        root: str | os.PathLike,
        split: str,
        spec: WindowSpec,
        *,
        stereo: bool,
        scenes: set[str] | None = None,
        seed: int = 0,
        augment: bool = True,
        progress: bool = True,
    ):
        super().__init__(root, split, spec, stereo, scenes, seed, augment, progress)
        w = spec.window
        # index: (sequence, first step, length, known steps), the windows of the tracker's schedule
        for s, item in enumerate(self.sequences):
            T = item["timestamps"].shape[0]
            if T < w:
                raise EtsimError(f"sequence {item['id']} has {T} steps, fewer than the window of {w}")
            self.index += [(s, v.lo, v.hi - v.lo, v.known - v.lo) for v in window_schedule(T, w, spec.warmup)]

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        """Window ``i``: sensor data, initial estimates, targets (see the module docstring)."""
        s, start, w, known = self.index[i]
        seq, spec, rng = self.sequences[s], self.spec, self._rng(i)
        sl = slice(start, start + w)
        pts = self._points(seq["trajs_2d"].shape[1], rng)
        out = self._slice(seq, sl, pts)
        gt_xy = out["trajs_2d"].numpy().astype(np.float64)
        out["xy_init"] = torch.from_numpy(self._init(gt_xy, known, spec.init_noise_px, rng)).float()
        if self.stereo:
            gt_d = out["disparity"].numpy().astype(np.float64)[..., None]
            d0 = self._init(gt_d, known, spec.disparity_noise_px, rng)[..., 0]
            out["disparity_init"] = torch.from_numpy(np.clip(d0, 0.0, None)).float()
        return self._augmented(out, rng)

    def _init(self, gt: np.ndarray, known: int, noise: float, rng: np.random.Generator) -> np.ndarray:
        """Initial estimates (w, n, c) from the truth ``gt`` (w, n, c), as the tracker would start them.

        No ``known`` steps: the exact first value everywhere (the queries, or the matched disparity plus
        noise for ``c == 1``); else the known steps plus noise, extrapolated.
        """
        if not known:
            start = gt[0] + (rng.normal(0.0, noise, gt[0].shape) if gt.shape[-1] == 1 else 0.0)
            return np.repeat(start[None], len(gt), axis=0)
        estimates = gt[:known] + rng.normal(0.0, noise, gt[:known].shape)
        return extrapolate_half(estimates, len(gt))


class TrainSequences(_CachedSequences):
    """Whole sequences of ``split`` from their first step, cut to at most ``steps`` steps, for unrolling.

    An item holds what a :class:`TrainWindows` item holds over all its steps, without initial estimates
    (the unroll makes them, :mod:`etsim.train.unroll`) but with ``disparity_init`` (N,) for stereo: the
    truth at the queries plus ``disparity_noise_px`` of noise, standing in for the tracker's stereo match.
    The same augmentations, drawn the same way; without ``augment`` every point, in order.

    Each sequence is an item once per stride ``s`` of ``strides``: steps ``0, s, 2 s, ...``, each with the
    events since the previous one merged (:func:`~etsim.events.representations.merge_sbt_max`), the
    motion of a camera ``s`` times faster. Step 0 keeps its own one-step window (nothing earlier was
    recorded). Why: the model loses fast points most (docs/tracking-eval.md), and the generated
    scenes move slower on the whole than some test scenes.
    """

    def __init__(
        self,
        root: str | os.PathLike,
        split: str,
        spec: WindowSpec,
        *,
        stereo: bool,
        steps: int | None = None,
        scenes: set[str] | None = None,
        seed: int = 0,
        augment: bool = True,
        progress: bool = True,
        strides: tuple[int, ...] = (1,),
    ):
        super().__init__(root, split, spec, stereo, scenes, seed, augment, progress)
        for stride in strides:
            for s, item in enumerate(self.sequences):
                T = -(-item["timestamps"].shape[0] // stride)  # steps 0, stride, 2 stride, ...
                if T < 2:
                    raise EtsimError(
                        f"sequence {item['id']} has {T} steps at stride {stride}; unrolling needs at least 2"
                    )
                self.index.append((s, 0, T if steps is None else min(T, steps), stride))

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        """Sequence ``i``'s first ``length`` steps at its stride, a subset of its points, maybe flipped."""
        s, _, T, stride = self.index[i]
        seq, rng = self.sequences[s], self._rng(i)
        n_all = seq["trajs_2d"].shape[1]
        pts = self._points(n_all, rng) if self.augment else torch.arange(n_all)  # validation: all, in order
        out = self._slice(seq, slice(0, stride * (T - 1) + 1, stride), pts)
        if self.stereo:
            d0 = out["disparity"][0].numpy() + rng.normal(0.0, self.spec.disparity_noise_px, len(pts))
            out["disparity_init"] = torch.from_numpy(np.clip(d0, 0.0, None)).float()
        return self._augmented(out, rng)


def _merged_steps(events: torch.Tensor, sl: slice) -> torch.Tensor:
    """Event tensors (T, C, H, W) of steps ``sl`` (from 0, step s), each merged with the s - 1 before.

    Step 0 keeps its own window: nothing earlier was recorded.
    """
    s = sl.step
    out = [events[0].float()]
    for k in range(s, sl.stop, s):
        out.append(torch.from_numpy(merge_sbt_max(events[k - s + 1 : k + 1].float().numpy())))
    return torch.stack(out)


class LengthBatches(torch.utils.data.Sampler):
    """Batches of windows of one length: this rank's share of each (seed, epoch)-shuffled global batch.

    Every global batch holds ``batch_size`` windows of equal length (with ``drop_last``, a length's
    leftover windows wait for the next epoch's shuffle; without it they form a smaller batch, for
    validation); rank r takes the r-th slice of each. ``skip`` drops the first batches of the epoch, for a
    resume in the middle of one.
    """

    def __init__(
        self,
        windows: _CachedSequences,
        batch_size: int,
        seed: int,
        rank: int = 0,
        world: int = 1,
        drop_last: bool = True,
    ):
        if batch_size % world:
            raise EtsimError(f"batch_size {batch_size} is not divisible by the {world} processes")
        self.windows, self.batch_size, self.seed, self.rank, self.world = (
            windows,
            batch_size,
            seed,
            rank,
            world,
        )
        self.drop_last, self.epoch, self.skip = drop_last, 0, 0

    def global_batches(self) -> list[np.ndarray]:
        """All global batches of the epoch, in order."""
        rng = np.random.default_rng((self.seed, self.epoch, 7))
        lengths = np.array([entry[2] for entry in self.windows.index])
        batches = []
        for length in np.unique(lengths):
            idx = rng.permutation(np.flatnonzero(lengths == length))
            n = len(idx) // self.batch_size if self.drop_last else -(-len(idx) // self.batch_size)
            batches += [idx[k * self.batch_size : (k + 1) * self.batch_size] for k in range(n)]
        return [batches[k] for k in rng.permutation(len(batches))]

    def __iter__(self):
        per = self.batch_size // self.world
        for batch in self.global_batches()[self.skip :]:
            yield batch[self.rank * per : (self.rank + 1) * per].tolist()

    def __len__(self) -> int:
        return max(len(self.global_batches()) - self.skip, 0)


def _mirror(item: dict[str, torch.Tensor], axis: int) -> dict[str, torch.Tensor]:
    """The window (or sequence) mirrored left-right (``axis`` 0) or upside down (1).

    Left-right: images along W, x -> W-1-x, cx -> W-1-cx, X -> -X; upside down the same along H, y, cy
    and Y. The right camera's events, where there are any, mirror too: upside down a rectified pair
    stays one (its rows stay rows, the right camera on the right) and the disparities stay; left-right
    it would not, so :meth:`_CachedSequences._augmented` mirrors stereo upside down only.
    """
    size = item["events"].shape[-1 - axis]
    out = dict(item)
    for key in ("events", "events_right", "depth", "ref_gray"):
        if key in item:
            out[key] = item[key].flip(-1 - axis)
    for key in ("queries", "trajs_2d", "xy_init"):
        if key in item:
            xy = item[key].clone()
            xy[..., axis] = (size - 1) - xy[..., axis]
            out[key] = xy
    K = item["intrinsics"].clone()
    K[axis, 2] = (size - 1) - K[axis, 2]
    out["intrinsics"] = K
    xyz = item["trajs_3d_cam"].clone()
    xyz[..., axis] = -xyz[..., axis]
    out["trajs_3d_cam"] = xyz
    return out


def _shift_disparity(item: dict[str, torch.Tensor], shift: int) -> dict[str, torch.Tensor]:
    """The stereo window (or sequence) with its right view moved ``shift`` px left: disparity d -> d + shift.

    Why: the disparities of the generated data cluster (docs/tracking-eval.md), and a model trained
    on them regresses towards them; moved, the same left/right patterns come with other disparities. The
    right events move by whole pixels (zeros enter at the edge), so they stay exact; the 3D targets scale
    by d / (d + shift), the depth ``fx b / (d + shift)`` the new disparities stand for at the same pixels
    (a scene nearer or farther along each ray). NaN disparities (behind the camera) stay, their 3D too.
    """
    if shift == 0:
        return item
    out = dict(item)
    right = torch.zeros_like(item["events_right"])
    if shift > 0:
        right[..., :-shift] = item["events_right"][..., shift:]
    else:
        right[..., -shift:] = item["events_right"][..., :shift]
    out["events_right"] = right
    d = item["disparity"]
    scale = torch.where(d.isfinite() & (d + shift > 0), d / (d + shift), torch.ones_like(d))
    out["disparity"] = d + shift
    out["trajs_3d_cam"] = item["trajs_3d_cam"] * scale[..., None]
    if "disparity_init" in item:
        out["disparity_init"] = (item["disparity_init"] + shift).clamp(min=0.0)
    return out


def transpose_batch(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A collated mono+depth batch with x and y swapped: images transposed, (x, y) -> (y, x), X <-> Y.

    The camera frame's X and Y swap (a mirror, like the flip), so the intrinsics swap fx with fy and cx
    with cy and every 3D point still projects onto its 2D track; images are made contiguous, as the
    patch sampler reads them.
    """
    out = dict(batch)
    for key in ("events", "depth", "ref_gray"):
        out[key] = batch[key].transpose(-1, -2).contiguous()
    for key in ("queries", "trajs_2d", "xy_init", "trajs_3d_cam"):
        if key in batch:
            swapped = batch[key].clone()
            swapped[..., 0], swapped[..., 1] = batch[key][..., 1], batch[key][..., 0]
            out[key] = swapped
    K = batch["intrinsics"].clone()
    K[..., 0, 0], K[..., 1, 1] = batch["intrinsics"][..., 1, 1], batch["intrinsics"][..., 0, 0]
    K[..., 0, 2], K[..., 1, 2] = batch["intrinsics"][..., 1, 2], batch["intrinsics"][..., 0, 2]
    out["intrinsics"] = K
    return out
