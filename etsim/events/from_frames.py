"""Events from a ``frames.h5`` of ``etsim render``: each camera's gray frames through the pixel model.

Event times ``t`` count microseconds from the first frame; the file's ``t_offset`` holds that frame's sim
time in microseconds, so ``t + t_offset`` is the sim time (``etsim render`` starts at 0: ``t_offset`` 0).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from etsim.errors import EtsimError
from etsim.events.config import EventConfig
from etsim.events.events_file import EventFileWriter
from etsim.events.pixel_model import EventSimulator
from etsim.events.simulate import camera_seeds
from etsim.events.types import EVENT_DTYPE, to_us
from etsim.files import partial_path
from etsim.render.frames_file import FramesFile


def right_events_path(path: Path) -> Path:
    """Where the right camera's events go beside ``path``: ``events.h5`` -> ``events_right.h5``."""
    return path.with_name(f"{path.stem}_right{path.suffix}")


def events_from_frames(
    frames_path: Path, config: EventConfig, seed: int, out_path: Path, *, checkpoint_frames: int = 500
) -> list[Path]:
    """Write the events of every camera in ``frames_path``; a killed run resumes at its last checkpoint."""
    frames_path, out_path = Path(frames_path), Path(out_path)
    with FramesFile(frames_path) as probe:
        cameras = ["left", "right"] if probe.stereo else ["left"]
        _check_times(frames_path, probe.t)
    paths = [out_path, right_events_path(out_path)][: len(cameras)]
    for path in paths:
        if path.is_dir():
            raise EtsimError(f"--out {path}: a folder; give the events file, e.g. {path / 'events.h5'}")
        if path.resolve() == frames_path.resolve():
            raise EtsimError(f"--out {path}: the frames file itself; the events would replace the frames")
    seeds = camera_seeds(seed, len(cameras))
    return [
        _one_camera(frames_path, camera, config, cam_seed, path, checkpoint_frames)
        for camera, cam_seed, path in zip(cameras, seeds, paths, strict=True)
    ]


def _check_times(path: Path, t: np.ndarray) -> None:
    """Raise EtsimError unless the frames file holds frames at finite, strictly increasing times."""
    if len(t) == 0:
        raise EtsimError(f"{path}: no frames (an empty frames file has no events to simulate)")
    bad = np.flatnonzero(~np.isfinite(t))
    if len(bad):
        raise EtsimError(f"{path}: frame {bad[0]} has time t={t[bad[0]]}")
    back = np.flatnonzero(np.diff(t) <= 0)
    if len(back):
        i = int(back[0])
        raise EtsimError(
            f"{path}: frame times must increase, but t[{i + 1}]={t[i + 1]} s follows t[{i}]={t[i]} s"
        )


def _shifted(events: np.ndarray, t0_us: int) -> np.ndarray:
    """``events`` with ``t0_us`` taken off their times (sim time to time from the first frame)."""
    out = events.astype(EVENT_DTYPE, copy=True)
    out["t"] -= t0_us
    return out


def _one_camera(
    frames_path: Path, camera: str, config: EventConfig, seed: int, out_path: Path, checkpoint_frames: int
) -> Path:
    """Write one camera's events; a failure before the first checkpoint leaves no partial file."""
    with FramesFile(frames_path, camera) as frames:
        sensor = EventSimulator(frames.height, frames.width, config, seed=seed)
        t0_us = to_us(float(frames.t[0]))
        job = json.dumps(
            {
                "frames": str(frames_path.resolve()),
                "camera": camera,
                "config": config.model_dump(mode="json"),
                "seed": seed,
                "n": len(frames),
                "t0_us": t0_us,
                # the frames' own job and the file's identity: a re-rendered frames.h5 starts afresh
                "frames_job": str(frames.attrs.get("job", "")),
                "frames_stat": [frames_path.stat().st_size, frames_path.stat().st_mtime_ns],
            },
            sort_keys=True,
        )
        attrs = {
            "config": sensor.config.model_dump_json(),
            "seed": seed,
            "source": str(frames_path),
            "camera": camera,
            "scene": str(frames.attrs.get("scene", "")),
        }
        writer = EventFileWriter(
            out_path, width=frames.width, height=frames.height, attrs=attrs, job=job, t_offset_us=t0_us
        )
        start = 0
        if writer.resumed_state is not None:
            state = writer.resumed_state
            start = int(state.pop("next_frame"))
            sensor.load_state_dict(state)
        resumable = start > 0
        try:
            with writer:
                for i in tqdm(
                    range(start, len(frames)),
                    desc=f"events {camera}",
                    unit="frame",
                    initial=start,
                    total=len(frames),
                    disable=None,
                ):
                    t = float(frames.t[i])
                    writer.append(_shifted(sensor.step(frames.image("gray", i), t), t0_us), to_us(t) - t0_us)
                    if (i + 1) % checkpoint_frames == 0 and i + 1 < len(frames):
                        writer.checkpoint({**sensor.state_dict(), "next_frame": np.array(i + 1)})
                        resumable = True
                return writer.close(to_us(float(frames.t[-1])) - t0_us)
        except BaseException:
            if not resumable:  # a partial file without a checkpoint is never resumed
                partial_path(out_path).unlink(missing_ok=True)
            raise
