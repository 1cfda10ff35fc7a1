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

from etsim.render.frame import Frame
from etsim.render.stream import FrameStream, tick_times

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


def _create_datasets(f: h5py.File, stream: FrameStream, job: FramesJob) -> None:
    scene = stream.scene
    H, W = scene.height, scene.width
    groups = [f] if not scene.stereo else [f, f.create_group("right")]
    for g in groups:
        g.create_dataset("K", data=scene.K)
        g.create_dataset("t", shape=(0,), maxshape=(None,), dtype="f8", chunks=(4096,))
        g.create_dataset("T_wc", shape=(0, 4, 4), maxshape=(None, 4, 4), dtype="f8", chunks=(256, 4, 4))
        images = {"gray": ((), "f4"), "depth": ((), "f4")}
        if job.rgb:
            images["rgb"] = ((3,), "u1")
        if job.segmentation:
            images.update(geom_id=((), "i4"), body_id=((), "i4"))
        for name, (extra, dtype) in images.items():
            g.create_dataset(
                name,
                shape=(0, H, W, *extra),
                maxshape=(None, H, W, *extra),
                dtype=dtype,
                chunks=(1, H, W, *extra),
                **_COMPRESSION,
            )
    f.attrs.update(width=W, height=H, rate=job.rate, seed=job.seed, scene=job.scene_name, seconds=job.seconds)
    if scene.stereo:
        f.attrs["baseline"] = scene.baseline
    f.attrs["job"] = job.key()


def _append(f: h5py.File, frames: list[Frame]) -> None:
    """Append a batch of frames to every dataset of every camera group."""
    n0 = f["t"].shape[0]
    n1 = n0 + len(frames)
    groups = [f] if "right" not in f else [f, f["right"]]
    for i, g in enumerate(groups):
        views = [fr.views[i] for fr in frames]
        columns = {"t": np.array([fr.t for fr in frames]), "T_wc": np.stack([v.T_wc for v in views])}
        for name in ("gray", "depth", "rgb", "geom_id", "body_id"):
            if name in g:
                columns[name] = np.stack([getattr(v, name) for v in views])
        for name, values in columns.items():
            g[name].resize(n1, axis=0)
            g[name][n0:n1] = values


def _open_partial(partial: Path, job: FramesJob) -> h5py.File | None:
    """Reopen a partial file of the same job to resume it, or return None (and delete a stale one)."""
    if not partial.exists():
        return None
    try:
        f = h5py.File(partial, "a")
        if f.attrs.get("job") == job.key() and "resume_state" in f.attrs:
            return f
        f.close()
    except OSError:  # a file killed mid-write may be unreadable: start over
        pass
    partial.unlink()
    return None


def write_frames(stream: FrameStream, job: FramesJob, out_path: Path, *, flush_every: int = 100) -> Path:
    """Render ``job`` through ``stream`` into ``out_path``; a killed run resumes from its last flush."""
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    partial = out_path.with_name(f".{out_path.name}.partial")
    times = tick_times(job.seconds, job.rate)
    f = _open_partial(partial, job)
    if f is None:
        f = h5py.File(partial, "w")
        _create_datasets(f, stream, job)
        start = 0
    else:
        start = f["t"].shape[0]
        state = np.asarray(f.attrs["resume_state"])
        stream.sim.restore(state, float(times[start - 1]), _STATE_SPEC)
    with f:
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
                _append(f, batch)
                f.attrs["resume_state"] = stream.sim.state(_STATE_SPEC)
                f.flush()
                batch = []
        del f.attrs["resume_state"]
    os.replace(partial, out_path)
    return out_path
