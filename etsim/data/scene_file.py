"""One dataset scene on disk: its events (DSEC layout) and its sequences (PointOdyssey key names).

Layout of ``scenes/<scene>.h5`` (Blosc-compressed: ``import hdf5plugin`` before h5py reads it):

- the left camera's events at the root, exactly as an events file (``/events/{x,y,t,p}``,
  ``/ms_to_idx``, ``/t_offset``, attributes ``width``, ``height``, ``duration_us``, ``config``, ``seed``),
  so :class:`~etsim.events.events_file.EventFile` opens it; for stereo the right camera's under
  ``/right/`` (``EventFile(path, "right")``);
- ``/sequences/<k>/`` per sequence ``k`` (``0000``, ``0001``, ...), T steps and N points:
  ``trajs_2d`` (T,N,2) float64 px (left camera), ``trajs_3d`` (T,N,3) float64 m world, ``visibs`` (T,N)
  bool, ``intrinsics`` (T,3,3), ``extrinsics`` (T,4,4) world-to-camera (``T_cw``), ``timestamps`` (T,)
  float64 s, ``depths`` (T,H,W) float32 m, ``ref_gray`` (H,W) float32 linear gray at the first step,
  ``point_depth`` (T,N) float32 m (camera z), ``body_ids`` (N,) int32, and for stereo ``disparity``
  (T,N) float32 px and ``baseline`` (attribute); attributes ``start`` (tracking step), ``length``,
  ``n_points``;
- root attributes ``scene``, ``split``, ``kind``, ``scene_seed``, ``stereo``, ``tracking_rate``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import h5py
import hdf5plugin
import numpy as np

from etsim.errors import EtsimError
from etsim.events.events_file import EventFile
from etsim.files import atomic_path, naming_file

_COMPRESSION = hdf5plugin.Blosc(cname="lz4", clevel=5, shuffle=hdf5plugin.Blosc.SHUFFLE)
#: Per-sequence arrays: name -> (dtype, rank); ``disparity`` only for stereo.
SEQUENCE_ARRAYS = {
    "trajs_2d": ("f8", 3),
    "trajs_3d": ("f8", 3),
    "visibs": ("?", 2),
    "intrinsics": ("f8", 3),
    "extrinsics": ("f8", 3),
    "timestamps": ("f8", 1),
    "depths": ("f4", 3),
    "ref_gray": ("f4", 2),
    "point_depth": ("f4", 2),
    "body_ids": ("i4", 1),
}
STEREO_ARRAYS = {"disparity": ("f4", 2)}


@dataclass(frozen=True)
class SequenceData:
    """One selected window's arrays (the keys of :data:`SEQUENCE_ARRAYS`, plus ``disparity`` for stereo)."""

    start: int
    arrays: dict[str, np.ndarray]

    @property
    def length(self) -> int:
        """Tracking steps in the sequence."""
        return len(self.arrays["timestamps"])

    @property
    def n_points(self) -> int:
        """Tracked points in the sequence."""
        return self.arrays["trajs_2d"].shape[1]


def sequence_key(k: int) -> str:
    """The group name of the ``k``-th sequence of a scene."""
    return f"{k:04d}"


def write_scene_file(
    path: Path, events: list[Path], sequences: list[SequenceData], attrs: dict, baseline: float | None
) -> Path:
    """Write a scene file atomically from its event files (left, [right]) and its selected sequences."""
    with atomic_path(path, suffix=".h5") as tmp, h5py.File(tmp, "w") as f:
        for i, src_path in enumerate(events):
            with h5py.File(src_path, "r") as src:
                dst = f if i == 0 else f.create_group("right")
                for name in ("events", "ms_to_idx", "t_offset"):
                    src.copy(src[name], dst, name)
                dst.attrs.update({k: v for k, v in src.attrs.items() if k != "job"})
        f.attrs.update(attrs)
        group = f.create_group("sequences")
        for k, seq in enumerate(sequences):
            g = group.create_group(sequence_key(k))
            g.attrs.update(start=seq.start, length=seq.length, n_points=seq.n_points)
            if baseline is not None:
                g.attrs["baseline"] = baseline
            for name, value in seq.arrays.items():
                kw = _COMPRESSION if name == "depths" else {}
                g.create_dataset(
                    name, data=value, chunks=(1, *value.shape[1:]) if name == "depths" else None, **kw
                )
    return Path(path)


def file_checksum(path: Path) -> str:
    """SHA-256 of a file's bytes, in 1 MiB reads."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class SceneFile:
    """Read access to a scene file: attributes, sequences by key, the events of each camera."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise EtsimError(f"{self.path}: no such scene file")
        try:
            self._f = h5py.File(self.path, "r")
        except OSError as err:
            raise EtsimError(f"{self.path}: not a readable HDF5 scene file ({err})") from None
        if "sequences" not in self._f or "events" not in self._f:
            self._f.close()
            raise EtsimError(f"{self.path}: not a scene file (no /sequences or /events)")
        try:
            with naming_file(self.path):
                attrs = self._f.attrs.items()
                self.attrs = {k: v.item() if isinstance(v, np.generic) else v for k, v in attrs}
        except EtsimError:
            self._f.close()
            raise
        self.stereo = bool(self.attrs.get("stereo", False))
        self.width, self.height = int(self.attrs["width"]), int(self.attrs["height"])

    @property
    def sequence_keys(self) -> list[str]:
        """The sequence group names, in order."""
        return sorted(self._f["sequences"])

    def sequence(self, key: str) -> dict[str, np.ndarray]:
        """The arrays of sequence ``key``, shapes checked, plus ``start`` (and ``baseline`` for stereo)."""
        if key not in self._f["sequences"]:
            raise EtsimError(f"{self.path}: no sequence {key!r}")
        g = self._f["sequences"][key]
        names = {**SEQUENCE_ARRAYS, **(STEREO_ARRAYS if self.stereo else {})}
        out: dict[str, np.ndarray] = {}
        try:
            for name, (_, rank) in names.items():
                if name not in g:
                    raise EtsimError(f"{self.path}: sequence {key}: dataset {name!r} is missing")
                out[name] = g[name][()]
                if out[name].ndim != rank:
                    raise EtsimError(
                        f"{self.path}: sequence {key}: {name} has rank {out[name].ndim}, not {rank}"
                    )
        except (OSError, RuntimeError) as err:  # a corrupted chunk or attribute header
            raise EtsimError(f"{self.path}: sequence {key}: unreadable data ({err})") from None
        _check_shapes(
            self.path, key, out, int(g.attrs["length"]), int(g.attrs["n_points"]), self.height, self.width
        )
        out["start"] = np.array(int(g.attrs["start"]))
        if self.stereo:
            out["baseline"] = np.array(float(g.attrs["baseline"]))
        return out

    def events(self, camera: str = "left") -> EventFile:
        """The events of ``camera`` (``left`` or, for stereo, ``right``)."""
        if camera == "right" and not self.stereo:
            raise EtsimError(f"{self.path}: a mono scene has no right camera")
        return EventFile(self.path, "/" if camera == "left" else "right")

    def check_events(self, camera: str = "left") -> None:
        """Raise naming the file unless ``camera``'s events are in range, in order and as ms_to_idx says."""
        self.events(camera).close()  # the layout and its attributes
        g = self._f if camera == "left" else self._f["right"]
        where = f"{self.path}: {camera} events"
        try:
            x, y, t, p = (g[f"events/{c}"][()] for c in "xytp")
            ms_to_idx = g["ms_to_idx"][()]
        except OSError as err:  # a corrupted chunk
            raise EtsimError(f"{where}: unreadable data ({err})") from None
        duration_us = int(g.attrs["duration_us"])
        if len(t) and (x.max() >= self.width or y.max() >= self.height or p.max() > 1):
            raise EtsimError(f"{where}: x, y or p outside the {self.width}x{self.height} image or {{0, 1}}")
        if len(t) and (t[0] < 0 or t[-1] > duration_us or (np.diff(t) < 0).any()):
            raise EtsimError(f"{where}: t is not in time order within [0, duration_us={duration_us}]")
        if (len(ms_to_idx) - 1) * 1000 < duration_us:
            raise EtsimError(f"{where}: ms_to_idx has {len(ms_to_idx)} entries, short of {duration_us} us")
        expected = np.searchsorted(t, np.arange(len(ms_to_idx), dtype=np.int64) * 1000, side="left")
        if not np.array_equal(ms_to_idx, expected):
            k = int(np.flatnonzero(ms_to_idx != expected)[0])
            raise EtsimError(
                f"{where}: ms_to_idx[{k}] = {ms_to_idx[k]}, but {expected[k]} of the {len(t)} events "
                f"come before {k} ms: events are missing or out of place"
            )

    def close(self) -> None:
        """Close the file."""
        self._f.close()

    def __enter__(self) -> SceneFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _check_shapes(path: Path, key: str, a: dict[str, np.ndarray], T: int, N: int, H: int, W: int) -> None:
    """Raise naming the array whose shape disagrees with the sequence's length, points and image size."""
    expected = {
        "trajs_2d": (T, N, 2),
        "trajs_3d": (T, N, 3),
        "visibs": (T, N),
        "intrinsics": (T, 3, 3),
        "extrinsics": (T, 4, 4),
        "timestamps": (T,),
        "depths": (T, H, W),
        "ref_gray": (H, W),
        "point_depth": (T, N),
        "body_ids": (N,),
        "disparity": (T, N),
    }
    for name, value in a.items():
        if value.shape != expected[name]:
            raise EtsimError(
                f"{path}: sequence {key}: {name} has shape {value.shape}, expected {expected[name]}"
            )
