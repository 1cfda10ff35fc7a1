"""``frames.h5``: rendered gray and depth of a scene, written in chunks, atomically, resumable.

Layout (per camera; the right camera of a stereo rig under ``/right/``): ``/gray`` (T, H, W) float32
linear intensity, ``/depth`` (T, H, W) float32 m, ``/T_wc`` (T, 4, 4) float64, ``/K`` (3, 3) float64,
``/t`` (T,) float64 s; optional ``/rgb`` (T, H, W, 3) uint8 and ``/geom_id``, ``/body_id`` (T, H, W)
int32. Attributes: ``width``, ``height``, ``rate``, ``seed``, ``scene`` and, for stereo, ``baseline``.
Images are Blosc-compressed through hdf5plugin: ``import hdf5plugin`` before reading with h5py.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import hdf5plugin
import mujoco
import numpy as np
from tqdm import tqdm

from etsim.errors import EtsimError
from etsim.files import naming_file
from etsim.render.frame import Frame
from etsim.render.stream import FrameStream, tick_times
from etsim.scene.build import BuiltScene
from etsim.segments import SegmentedWriter, SegmentFolder, check_not_partial

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
_COMPRESSION = hdf5plugin.Blosc(cname="lz4", clevel=5, shuffle=hdf5plugin.Blosc.SHUFFLE)


@dataclass(frozen=True)
class FramesJob:
    """What a frames file holds; a partial file is resumed only if its job is identical."""

    scene_yaml: str  # the exact spec rendered, as YAML
    scene_name: str
    seconds: float
    rate: float
    seed: int
    rgb: bool = False
    segmentation: bool = False

    def key(self) -> str:
        """A canonical string of the job, stored in the partial file."""
        return json.dumps(self.__dict__, sort_keys=True)


#: Per-view image datasets: name -> (trailing shape, dtype).
IMAGE_FIELDS = {
    "gray": ((), "f4"),
    "depth": ((), "f4"),
    "rgb": ((3,), "u1"),
    "geom_id": ((), "i4"),
    "body_id": ((), "i4"),
}


class FramesWriter(SegmentedWriter):
    """Appends rendered frames to a ``frames.h5``-layout file; ``close()`` writes the file whole.

    ``fields`` picks the image datasets stored per view. Each :meth:`checkpoint` finishes a segment of
    the partial output (:class:`etsim.segments.SegmentFolder`); a writer of the same ``job`` key resumes
    there: :attr:`resume_state` then holds the state saved with it and :attr:`n_frames` the frames
    before it. ``close()`` merges the segments into the output path atomically.
    """

    def __init__(
        self, out_path: Path, scene: BuiltScene, job: str, attrs: dict, fields: tuple[str, ...]
    ) -> None:
        self.path = Path(out_path)
        self._scene, self._job, self._attrs, self._fields = scene, job, dict(attrs), fields
        self._segments = SegmentFolder(self.path, job)
        self._current: h5py.File | None = None
        self._closed = False
        self._done: list[tuple[int, np.ndarray | None]] = [(0, None)]  # (frames so far, state) per checkpoint
        self._resume()

    def _read_segment(self, k: int) -> tuple[int, np.ndarray]:
        """Finished segment ``k``'s frame count and state, checked against the layout (ValueError if off)."""
        H, W = self._scene.height, self._scene.width
        with h5py.File(self._segments.path(k), "r") as f:
            n = int(f.attrs["n_frames"])
            for g in _groups(f):
                t = g["t"][...]
                if len(t) != n or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
                    raise ValueError("frame times missing, out of order or not finite")
                if g["T_wc"].shape != (n, 4, 4) or sorted(set(g) & set(IMAGE_FIELDS)) != sorted(self._fields):
                    raise ValueError("poses or image fields off the layout")
                for name in self._fields:
                    if g[name].shape[:3] != (n, H, W):
                        raise ValueError(f"{name} images of shape {g[name].shape}")
            if (len(_groups(f)) == 2) != self._scene.stereo:
                raise ValueError("camera groups off the rig")
            return self._done[-1][0] + n, np.asarray(f.attrs["resume_state"])

    @property
    def resume_state(self) -> np.ndarray | None:
        """The state saved with the checkpoint this writer continues from; None when it starts afresh."""
        return self._done[-1][1]

    @property
    def n_frames(self) -> int:
        """Frames written so far."""
        return self._done[-1][0] + (self._current["t"].shape[0] if self._current is not None else 0)

    def _segment(self) -> h5py.File:
        """The segment being written, opened on first use."""
        if self._closed:
            raise EtsimError(f"frames writer for {self.path} is already closed")
        if self._current is None:
            self._current = self._segments.open_temp(self.checkpoints)
            _create_datasets(self._current, self._scene, self._fields)
        return self._current

    def append(self, frames: list[Frame]) -> None:
        """Append frames to every dataset of every view group."""
        f = self._segment()
        n0 = f["t"].shape[0]
        n1 = n0 + len(frames)
        for i, g in enumerate(_groups(f)):
            views = [fr.views[i] for fr in frames]
            columns = {"t": np.array([fr.t for fr in frames]), "T_wc": np.stack([v.T_wc for v in views])}
            for name in self._fields:
                columns[name] = np.stack([getattr(v, name) for v in views])
            for name, values in columns.items():
                g[name].resize(n1, axis=0)
                g[name][n0:n1] = values

    def checkpoint(self, state: np.ndarray) -> None:
        """Finish the current segment with ``state`` (the sim's, to resume from): a kill resumes here."""
        f = self._segment()
        n = f["t"].shape[0]
        f.attrs.update(n_frames=n, resume_state=state)
        f.close()
        self._current = None
        self._segments.commit(self.checkpoints)
        self._done.append((self._done[-1][0] + n, np.asarray(state)))

    def close(self) -> Path:
        """Merge the segments into the output path, atomically, and remove the partial output."""
        self._segment()  # an empty last segment when the last checkpoint ended the frames
        sources = self._merge_sources()
        with self._segments.merged() as tmp, h5py.File(tmp, "w") as out:
            _create_datasets(out, self._scene, self._fields)
            out.attrs.update(width=self._scene.width, height=self._scene.height, job=self._job, **self._attrs)
            if self._scene.stereo:
                out.attrs["baseline"] = self._scene.baseline
            for source in sources:
                with h5py.File(source, "r") as seg:
                    for g_out, g_in in zip(_groups(out), _groups(seg), strict=True):
                        _append_copy(g_out, g_in, self._fields)
        self._closed = True
        return self.path


def _create_datasets(f: h5py.File, scene: BuiltScene, fields: tuple[str, ...]) -> None:
    H, W = scene.height, scene.width
    for g in [f] if not scene.stereo else [f, f.create_group("right")]:
        g.create_dataset("K", data=scene.K)
        g.create_dataset("t", shape=(0,), maxshape=(None,), dtype="f8", chunks=(4096,))
        g.create_dataset("T_wc", shape=(0, 4, 4), maxshape=(None, 4, 4), dtype="f8", chunks=(256, 4, 4))
        for name in fields:
            extra, dtype = IMAGE_FIELDS[name]
            g.create_dataset(
                name,
                shape=(0, H, W, *extra),
                maxshape=(None, H, W, *extra),
                dtype=dtype,
                chunks=(1, H, W, *extra),
                **_COMPRESSION,
            )


def _groups(f: h5py.File) -> list[h5py.Group]:
    """The view groups of a frames layout: the root, and ``right`` for a stereo rig."""
    return [f] if "right" not in f else [f, f["right"]]


def _append_copy(dst: h5py.Group, src: h5py.Group, fields: tuple[str, ...]) -> None:
    """Append ``src``'s frames to ``dst``: times and poses by value, images as their compressed chunks."""
    n0, n = dst["t"].shape[0], src["t"].shape[0]
    for name in ("t", "T_wc"):
        dst[name].resize(n0 + n, axis=0)
        dst[name][n0:] = src[name][...]
    for name in fields:
        d, s = dst[name], src[name]
        d.resize(n0 + n, axis=0)
        zeros = (0,) * (s.ndim - 1)
        for i in range(n):  # one frame per chunk, so a chunk's bytes move without decompressing
            mask, chunk = s.id.read_direct_chunk((i, *zeros))
            d.id.write_direct_chunk((n0 + i, *zeros), chunk, mask)


def write_frames(stream: FrameStream, job: FramesJob, out_path: Path, *, flush_every: int = 100) -> Path:
    """Render ``job`` through ``stream`` into ``out_path``; a killed run resumes from its last flush."""
    times = tick_times(job.seconds, job.rate)
    fields = (
        "gray",
        "depth",
        *(("rgb",) if job.rgb else ()),
        *(("geom_id", "body_id") if job.segmentation else ()),
    )
    attrs = {"rate": job.rate, "seed": job.seed, "scene": job.scene_name, "seconds": job.seconds}
    writer = FramesWriter(out_path, stream.scene, job.key(), attrs, fields)
    start = writer.n_frames
    if writer.resume_state is not None:
        stream.sim.restore(writer.resume_state, float(times[start - 1]), _STATE_SPEC)
    try:
        batch: list[Frame] = []
        for k in tqdm(
            range(start, len(times)),
            desc=f"render {job.scene_name}",
            unit="frame",
            initial=start,
            total=len(times),
            disable=None,
        ):
            batch.append(stream.render_at(float(times[k])))
            if len(batch) == flush_every or k == len(times) - 1:
                writer.append(batch)
                writer.checkpoint(stream.sim.state(_STATE_SPEC))
                batch = []
    except BaseException:
        writer.abort()
        raise
    return writer.close()


class FramesFile:
    """Read access to one camera of a finished ``frames.h5``: its times, poses and images, frame by frame."""

    def __init__(self, path: Path, camera: str = "left") -> None:
        self.path = Path(path)
        check_not_partial(self.path, "etsim render")
        if not self.path.is_file():
            raise EtsimError(f"{self.path}: no such frames file")
        if camera not in ("left", "right"):
            raise EtsimError(f"camera must be 'left' or 'right', got {camera!r}")
        try:
            self._f = h5py.File(self.path, "r")
        except OSError as err:
            raise EtsimError(f"{self.path}: not an HDF5 frames file ({err})") from None
        try:
            with naming_file(self.path):
                self._open(camera)
        except EtsimError:
            self._f.close()
            raise

    def _open(self, camera: str) -> None:
        """Check the layout of ``camera`` and read its times, intrinsics and attributes."""
        if camera == "right" and "right" not in self._f:
            raise EtsimError(f"{self.path}: a mono frames file has no right camera")
        self._g = self._f if camera == "left" else self._f["right"]
        for name in ("t", "gray", "K", "T_wc"):
            if name not in self._g:
                raise EtsimError(f"{self.path}: no /{'' if camera == 'left' else 'right/'}{name} dataset")
        self.attrs = dict(self._f.attrs)
        self.t = self._g["t"][:]
        self.K = self._g["K"][:]
        gray = self._g["gray"]
        if gray.ndim != 3 or self.t.ndim != 1 or gray.shape[0] != len(self.t):
            raise EtsimError(
                f"{self.path}: /gray {gray.shape} and /t {self.t.shape} are not (T, H, W) images at T times"
            )
        self.height, self.width = gray.shape[1:3]
        self.stereo = "right" in self._f

    def __len__(self) -> int:
        return len(self.t)

    def image(self, name: str, i: int) -> np.ndarray:
        """Image dataset ``name`` (``gray``, ``depth``, ...) of frame ``i``."""
        if name not in self._g:
            raise EtsimError(f"{self.path}: no {name!r} images")
        with naming_file(self.path):
            return self._g[name][i]

    def close(self) -> None:
        """Close the file."""
        self._f.close()

    def __enter__(self) -> FramesFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
