"""Training windows: sequences of an EvD split cached in memory, cut into the tracker's sliding windows.

Each item is one window of one sequence, with ``points`` of its points (drawn without replacement while
there are enough, in a random order) and the initial estimates the streaming tracker
(``etsim.eval.learned``) would give the model there. Its two kinds of window:

- ``first``: the partial window ``[0, w/2)`` the tracker refines first; every step starts at the query;
- ``continued``: a full window ``[k w/2, k w/2 + w)``; its first half comes from a previous window (the
  truth plus ``init_noise_px`` of noise), the second half is extrapolation of it by a smoothing
  cubic spline (:func:`extrapolate_half`), as the tracker initialises each new half-window.

Windows of one length batch together (:class:`LengthBatches`).

Augmentations, and why: point subsets and orders (points have no order, and the spatial scans must not
learn one); random init noise (the previous window is never exact); for mono+depth a horizontal flip of
the whole window (events, depth, template, positions, intrinsics and 3D points), which doubles the motion
directions seen. Stereo is not flipped: a flipped rectified pair has its right camera on the left.
Every random draw comes from ``numpy.random.default_rng((seed, epoch, index))``, so an epoch's items do
not depend on the worker, the rank or on a resume in the middle of the epoch.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np
import torch
from scipy.interpolate import make_smoothing_spline
from tqdm import tqdm

from etsim.data.torch_dataset import EvdDataset
from etsim.errors import EtsimError

#: Item keys that are per-window tensors (the rest are per-sequence constants).
WINDOW_KEYS = ("events", "events_right", "depth", "trajs_2d", "trajs_3d_cam", "visibs", "disparity")


#: Smoothing of the extrapolating spline (``make_smoothing_spline``'s lam, steps^3). Measured on the
#: ``small`` dataset's training tracks, 6 known steps +/- 1 px noise extrapolated 6 steps: mean error
#: 2.6 px at lam 10, 3.6 px at lam 1, 65 px for an interpolating cubic spline, 11 px for no motion.
SPLINE_LAM = 10.0


@functools.cache
def _extrapolation_operator(known: int, total: int) -> np.ndarray:
    """The (total - known, known) matrix taking known positions to the extrapolated ones.

    The smoothing cubic spline is linear in the data for a fixed lam, so the operator is the spline of
    each unit vector; past the last knot it continues linearly with its end slope (a natural spline's
    extension). With fewer than 5 steps, too few for the spline, it is the least-squares line (the
    spline's limit for large lam).
    """
    t = np.arange(known, dtype=np.float64)
    future = np.arange(known, total, dtype=np.float64)
    if known < 5:
        A = np.stack([t, np.ones_like(t)], axis=1)
        return np.stack([future, np.ones_like(future)], axis=1) @ np.linalg.pinv(A)
    cols = []
    for j in range(known):
        spline = make_smoothing_spline(t, np.eye(known)[j], lam=SPLINE_LAM)
        cols.append(spline(t[-1]) + spline.derivative()(t[-1]) * (future - t[-1]))
    return np.stack(cols, axis=1)


def extrapolate_half(known: np.ndarray, total: int) -> np.ndarray:
    """Positions (total, ...) whose first ``len(known)`` steps are ``known``, the rest extrapolated.

    The extrapolation is a smoothing cubic spline (scipy ``make_smoothing_spline``, lam
    :data:`SPLINE_LAM`) through the known steps, continued linearly; one known step repeats.
    """
    k = len(known)
    if k >= total:
        return known[:total].copy()
    if k == 1:
        return np.repeat(known, total, axis=0)
    E = _extrapolation_operator(k, total)
    return np.concatenate([known, np.tensordot(E, known, axes=(1, 0))], axis=0)


@dataclass(frozen=True)
class WindowSpec:
    """How items are cut: window length, points per window, init noise, which augmentations."""

    window: int = 12
    points: int = 16
    init_noise_px: float = 1.0
    disparity_noise_px: float = 1.0
    flip: bool = True


class TrainWindows(torch.utils.data.Dataset):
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
        self.spec, self.stereo, self.seed, self.augment = spec, stereo, seed, augment
        self.epoch = 0
        ds = EvdDataset(root, split, cameras="stereo" if stereo else "left")
        keep = [i for i, sid in enumerate(ds.ids) if scenes is None or sid.split("/")[0] in scenes]
        if not keep:
            raise EtsimError(f"{root}: no sequences of split {split!r} in scenes {sorted(scenes or [])}")
        self.sequences = []
        for i in tqdm(keep, desc=f"caching {split} sequences", disable=not progress):
            item = ds[i]
            for key in ("events", "events_right"):
                if key in item:
                    item[key] = item[key].half()
            self.sequences.append(item)
        ds.close()
        w, half = spec.window, spec.window // 2
        #: (sequence, first step, length); the length-``w/2`` window at step 0 is the ``first`` one.
        self.index: list[tuple[int, int, int]] = []
        for s, item in enumerate(self.sequences):
            T = item["timestamps"].shape[0]
            if T < w:
                raise EtsimError(f"sequence {item['id']} has {T} steps, fewer than the window of {w}")
            self.index.append((s, 0, half))
            self.index += [(s, start, w) for start in range(0, T - w + 1, half)]

    def set_epoch(self, epoch: int) -> None:
        """Draw this epoch's augmentations (call before iterating, in every process)."""
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        """Window ``i``: sensor data, initial estimates, targets (see the module docstring)."""
        s, start, w = self.index[i]
        first = w < self.spec.window
        seq = self.sequences[s]
        rng = np.random.default_rng((self.seed, self.epoch, i))
        spec = self.spec
        sl = slice(start, start + w)
        n_all = seq["trajs_2d"].shape[1]
        n = spec.points
        pts = rng.permutation(n_all)[:n] if n_all >= n else rng.choice(n_all, n, replace=True)
        pts = torch.from_numpy(pts)
        gt_xy = seq["trajs_2d"][sl][:, pts].numpy().astype(np.float64)
        out = {
            "events": seq["events"][sl].float(),
            "ref_gray": seq["ref_gray"],
            "queries": seq["trajs_2d"][0][pts],
            "intrinsics": seq["intrinsics"][start],
            "trajs_2d": seq["trajs_2d"][sl][:, pts],
            "trajs_3d_cam": seq["trajs_3d_cam"][sl][:, pts],
            "visibs": seq["visibs"][sl][:, pts],
        }
        out["xy_init"] = torch.from_numpy(self._init(gt_xy, first, spec.init_noise_px, rng)).float()
        if self.stereo:
            out["events_right"] = seq["events_right"][sl].float()
            out["baseline"] = seq["baseline"]
            gt_d = seq["disparity"][sl][:, pts].numpy().astype(np.float64)[..., None]
            out["disparity"] = seq["disparity"][sl][:, pts]
            d0 = self._init(gt_d, first, spec.disparity_noise_px, rng)[..., 0]
            out["disparity_init"] = torch.from_numpy(np.clip(d0, 0.0, None)).float()
        else:
            out["depth"] = seq["depth"][sl]
        if self.augment and not self.stereo and spec.flip and rng.random() < 0.5:
            out = _flip(out)
        return out

    def _init(self, gt: np.ndarray, first: bool, noise: float, rng: np.random.Generator) -> np.ndarray:
        """Initial estimates (w, n, c) from the truth ``gt`` (w, n, c), as the tracker would start them.

        ``first``: the exact first value everywhere (the queries, or the matched disparity plus noise for
        ``c == 1``); else the first half plus noise, extrapolated.
        """
        if first:
            start = gt[0] + (rng.normal(0.0, noise, gt[0].shape) if gt.shape[-1] == 1 else 0.0)
            return np.repeat(start[None], len(gt), axis=0)
        half = len(gt) // 2
        known = gt[:half] + rng.normal(0.0, noise, gt[:half].shape)
        return extrapolate_half(known, len(gt))


class LengthBatches(torch.utils.data.Sampler):
    """Batches of windows of one length: this rank's share of each (seed, epoch)-shuffled global batch.

    Every global batch holds ``batch_size`` windows of equal length (with ``drop_last``, a length's
    leftover windows wait for the next epoch's shuffle; without it they form a smaller batch, for
    validation); rank r takes the r-th slice of each. ``skip`` drops the first batches of the epoch, for a
    resume in the middle of one.
    """

    def __init__(
        self,
        windows: TrainWindows,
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
        lengths = np.array([length for _, _, length in self.windows.index])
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


def _flip(item: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The window mirrored left-right: images along W, x -> W-1-x, cx -> W-1-cx, camera X -> -X."""
    W = item["events"].shape[-1]
    out = dict(item)
    for key in ("events", "depth", "ref_gray"):
        out[key] = item[key].flip(-1)
    for key in ("queries", "trajs_2d", "xy_init"):
        xy = item[key].clone()
        xy[..., 0] = (W - 1) - xy[..., 0]
        out[key] = xy
    K = item["intrinsics"].clone()
    K[0, 2] = (W - 1) - K[0, 2]
    out["intrinsics"] = K
    xyz = item["trajs_3d_cam"].clone()
    xyz[..., 0] = -xyz[..., 0]
    out["trajs_3d_cam"] = xyz
    return out
