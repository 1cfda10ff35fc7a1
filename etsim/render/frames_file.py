"""``frames.h5``: rendered gray and depth of a scene, written in chunks, atomically, resumable.

Layout (per camera; the right camera of a stereo rig under ``/right/``): ``/gray`` (T, H, W) float32
linear intensity, ``/depth`` (T, H, W) float32 m, ``/T_wc`` (T, 4, 4) float64, ``/K`` (3, 3) float64,
``/t`` (T,) float64 s; optional ``/rgb`` (T, H, W, 3) uint8 and ``/geom_id``, ``/body_id`` (T, H, W)
int32. Attributes: ``width``, ``height``, ``rate``, ``seed``, ``scene`` and, for stereo, ``baseline``.
Images are Blosc-compressed through hdf5plugin: ``import hdf5plugin`` before reading with h5py.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import hdf5plugin
import mujoco
import numpy as np
from tqdm import tqdm

from etsim.errors import EtsimError
from etsim.files import naming_file, partial_path
from etsim.render.frame import Frame
from etsim.render.stream import FrameStream, tick_times
from etsim.scene.build import BuiltScene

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


class FramesWriter:
    """Appends rendered frames to a ``frames.h5``-layout file through a partial file, then renames it.

    ``fields`` picks the image datasets stored per view. A partial of the same ``job`` key is
    reopened: :attr:`resume_state` then holds the state saved by the last :meth:`checkpoint` and
    :attr:`n_frames` the frames written before it.
    """

    def __init__(
        self, out_path: Path, scene: BuiltScene, job: str, attrs: dict, fields: tuple[str, ...]
    ) -> None:
        self.path = Path(out_path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.partial = partial_path(self.path)
        self.resume_state: np.ndarray | None = None
        self._f = _open_partial(self.partial, job)
        if self._f is None:
            self._f = h5py.File(self.partial, "w")
            _create_datasets(self._f, scene, fields)
            self._f.attrs.update(width=scene.width, height=scene.height, job=job, **attrs)
            if scene.stereo:
                self._f.attrs["baseline"] = scene.baseline
        else:
            self.resume_state = np.asarray(self._f.attrs["resume_state"])

    @property
    def n_frames(self) -> int:
        """Frames in the file so far."""
        return self._f["t"].shape[0]

    def append(self, frames: list[Frame]) -> None:
        """Append frames to every dataset of every view group."""
        n0, n1 = self.n_frames, self.n_frames + len(frames)
        groups = [self._f] if "right" not in self._f else [self._f, self._f["right"]]
        for i, g in enumerate(groups):
            views = [fr.views[i] for fr in frames]
            columns = {"t": np.array([fr.t for fr in frames]), "T_wc": np.stack([v.T_wc for v in views])}
            for name in IMAGE_FIELDS:
                if name in g:
                    columns[name] = np.stack([getattr(v, name) for v in views])
            for name, values in columns.items():
                g[name].resize(n1, axis=0)
                g[name][n0:n1] = values

    def truncate(self, n: int) -> None:
        """Drop every frame after the first ``n`` (to line up with another file's checkpoint)."""
        groups = [self._f] if "right" not in self._f else [self._f, self._f["right"]]
        for g in groups:
            for name in ("t", "T_wc", *IMAGE_FIELDS):
                if name in g:
                    g[name].resize(n, axis=0)

    def checkpoint(self, state: np.ndarray) -> None:
        """Save ``state`` (the sim's, to resume from) with the frames so far, and flush to disk."""
        self._f.attrs["resume_state"] = state
        self._f.flush()

    def close(self) -> Path:
        """Finish the file: drop the resume state and rename the partial onto the output path."""
        if "resume_state" in self._f.attrs:
            del self._f.attrs["resume_state"]
        self._f.close()
        os.replace(self.partial, self.path)
        return self.path

    def abort(self) -> None:
        """Close without finishing; the partial stays for a later resume."""
        self._f.close()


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


def _open_partial(partial: Path, job: str) -> h5py.File | None:
    """Reopen a partial file of the same job to resume it, or return None (and delete a stale one)."""
    if not partial.exists():
        return None
    try:
        f = h5py.File(partial, "a")
        if f.attrs.get("job") == job and "resume_state" in f.attrs:
            return f
        f.close()
    except OSError:  # a file killed mid-write may be unreadable: start over
        pass
    partial.unlink()
    return None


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
        if "resume_state" in self.attrs:  # the writer drops it on closing
            raise EtsimError(
                f"{self.path}: unfinished, the partial file of a killed or running `etsim render` "
                "(rerun it with the same options to finish the file)"
            )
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
