"""Scene -> adaptive-rate render -> events, streamed to disk without keeping frames; resumable.

Renders happen at every tracking step and, between steps, as often as the image motion needs
(:class:`etsim.events.stream.EventStream`). Writes ``events.h5`` (and ``events_right.h5``
for a stereo rig) and ``tracking.h5`` with poses and depth at the tracking rate (the ``frames.h5``
layout). The low-pass filter's stability does not constrain the render rate: the pixel model
solves it exactly between frames.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from etsim.errors import ConfigError
from etsim.events.config import EventConfig
from etsim.events.events_file import EventFileWriter
from etsim.events.pixel_model import EventSimulator
from etsim.events.stream import EventStream
from etsim.events.types import to_us
from etsim.render.frames_file import FramesWriter
from etsim.render.stream import FrameStream, tick_times
from etsim.scene.build import BuiltScene

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
#: File names in the output folder, per rig camera.
EVENT_FILES = ("events.h5", "events_right.h5")
TRACKING_FILE = "tracking.h5"


@dataclass(frozen=True)
class SimulateJob:
    """What one ``etsim simulate`` run produces; a partial output is resumed only for an identical job."""

    scene_yaml: str
    scene_name: str
    seconds: float
    config: EventConfig
    seed: int
    tracking_rate: float = 240.0
    bound_px: float = 0.5
    min_rate_hz: float = 240.0
    max_rate_hz: float = 20000.0
    gray: bool = False  # also store the gray image at each tracking step
    segmentation: bool = False  # also store the body id image at each tracking step

    def __post_init__(self) -> None:
        if not 0 < self.min_rate_hz <= self.max_rate_hz:
            raise ConfigError(
                f"render rates: need 0 < min_rate_hz <= max_rate_hz, got {self.min_rate_hz}, "
                f"{self.max_rate_hz}"
            )

    def key(self) -> str:
        """Canonical JSON of the job."""
        d = asdict(self)
        d["config"] = self.config.model_dump(mode="json")
        return json.dumps(d, sort_keys=True)


@dataclass
class SimulateReport:
    """What a run did: counts and wall time (for the command's summary and the benchmarks)."""

    paths: list[Path] = field(default_factory=list)
    renders: int = 0
    events: int = 0
    wall_s: float = 0.0
    #: Sim time this run resumed from (0 for a fresh run): the counts and the wall time cover the rest.
    resumed_s: float = 0.0
    #: Renders and events of the runs before the resume, as its checkpoint recorded them.
    renders_before: int = 0
    events_before: int = 0

    @property
    def total_renders(self) -> int:
        """Renders behind the whole output, resumed runs included."""
        return self.renders_before + self.renders

    @property
    def total_events(self) -> int:
        """Events in the whole output, resumed runs included."""
        return self.events_before + self.events


def camera_seeds(seed: int, n: int) -> list[int]:
    """Independent per-camera seeds (two sensors of a stereo rig have their own mismatch and noise)."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(n)]


def simulate(
    scene: BuiltScene, job: SimulateJob, out_dir: Path, *, checkpoint_steps: int = 240
) -> SimulateReport:
    """Run ``job`` on ``scene`` into ``out_dir``; a killed run resumes from its last checkpoint."""
    out_dir = Path(out_dir)
    steps = tick_times(job.seconds, job.tracking_rate)
    n_cams = len(scene.camera_ids)
    sensors = [
        EventSimulator(scene.height, scene.width, job.config, seed=s) for s in camera_seeds(job.seed, n_cams)
    ]
    writers, tracking = _open_outputs(scene, job, out_dir, sensors)
    report = SimulateReport()
    start = time.perf_counter()
    segmentation = job.segmentation or bool(scene.moving) or scene.has_free_bodies  # flow needs body ids
    with FrameStream(scene, segmentation=segmentation) as stream:
        resume = _resume_point(writers, tracking)
        if resume is None:  # nothing to resume, or checkpoints that do not agree: start afresh
            for w in (*writers, tracking):
                w.discard()
            writers, tracking = _open_outputs(scene, job, out_dir, sensors)
            t, k, ckpt = 0.0, 0, 0
        else:
            t, k, ckpt = _restore(resume, stream, sensors)
            report.resumed_s = t
            report.renders_before = int(resume[0]["renders_total"])
            report.events_before = int(resume[0]["events_total"])
        try:
            _run(stream, sensors, writers, tracking, job, steps, t, k, ckpt, checkpoint_steps, report)
        except BaseException:
            for w in (*writers, tracking):
                w.abort()
            raise
    # the steps cover [0, seconds] and end past it when seconds is not a whole number of them
    duration_us = max(to_us(job.seconds), to_us(float(steps[-1])))
    report.paths = [w.close(duration_us) for w in writers] + [tracking.close()]
    report.wall_s = time.perf_counter() - start
    return report


def _open_outputs(
    scene: BuiltScene, job: SimulateJob, out_dir: Path, sensors: list[EventSimulator]
) -> tuple[list[EventFileWriter], FramesWriter]:
    """The event writers (one per camera) and the tracking-rate frames writer, resumed where possible."""
    key = job.key()
    writers = [
        EventFileWriter(
            out_dir / EVENT_FILES[i],
            width=scene.width,
            height=scene.height,
            attrs={
                "config": sensor.config.model_dump_json(),
                "seed": sensor.seed,
                "scene": job.scene_name,
                "camera": ("left", "right")[i],
            },
            job=f"{key}/{i}",
        )
        for i, sensor in enumerate(sensors)
    ]
    attrs = {"rate": job.tracking_rate, "seed": job.seed, "scene": job.scene_name, "seconds": job.seconds}
    fields = ("depth", *(("gray",) if job.gray else ()), *(("body_id",) if job.segmentation else ()))
    return writers, FramesWriter(out_dir / TRACKING_FILE, scene, key, attrs, fields)


def _resume_point(writers: list[EventFileWriter], tracking: FramesWriter) -> list[dict] | None:
    """Roll every output back to the last checkpoint they all hold; its event files' states, or None.

    Outputs are checkpointed in turn (tracking frames, then right, then left events), so a kill between
    two of them leaves one checkpoint more in some. None when there is no common checkpoint, or when the
    outputs disagree on where it lies.
    """
    common = min(w.checkpoints for w in (*writers, tracking))
    if common == 0:
        return None
    for w in (*writers, tracking):
        w.rollback(common)
    states = [w.resumed_state for w in writers]
    agreed = {(int(s["ckpt"]), int(s["steps_done"])) for s in states}
    if agreed != {(common, tracking.n_frames)}:
        return None
    return states


def _restore(
    states: list[dict], stream: FrameStream, sensors: list[EventSimulator]
) -> tuple[float, int, int]:
    """Put the sim and the sensors back at the checkpoint: (time, steps done, checkpoint id)."""
    for sensor, state in zip(sensors, states, strict=True):
        sensor.load_state_dict(
            {k.removeprefix("pixel_"): v for k, v in state.items() if k.startswith("pixel_")}
        )
    master = states[0]
    t = float(master["t"])
    stream.sim.restore(master["sim"], t, _STATE_SPEC)
    return t, int(master["steps_done"]), int(master["ckpt"])


def _run(
    stream: FrameStream,
    sensors: list[EventSimulator],
    writers: list[EventFileWriter],
    tracking: FramesWriter,
    job: SimulateJob,
    steps: np.ndarray,
    t: float,
    k: int,
    ckpt: int,
    checkpoint_steps: int,
    report: SimulateReport,
) -> None:
    """The render -> events loop from time ``t`` with ``k`` tracking steps already written."""
    ticks = EventStream(
        stream, sensors, bound_px=job.bound_px, min_rate_hz=job.min_rate_hz, max_rate_hz=job.max_rate_hz
    )
    if k > 0:  # the checkpointed tick was rendered and fed already: only the next time is needed
        ticks.start(t, feed=False)
    batch = []
    bar = tqdm(total=len(steps), initial=k, desc=f"simulate {job.scene_name}", unit="step", disable=None)
    with bar:
        while k < len(steps):
            for tick in [ticks.start(t)] if k == 0 else ticks.until(float(steps[k])):
                for writer, events in zip(writers, tick.events, strict=True):
                    writer.append(events, to_us(tick.t))
                    report.events += len(events)
                report.renders += 1
            batch.append(tick.frame)
            k += 1
            bar.update()
            if k % checkpoint_steps == 0 and k < len(steps):
                ckpt += 1
                _checkpoint(stream, sensors, writers, tracking, batch, tick.t, k, ckpt, report)
                batch = []
        tracking.append(batch)


def _checkpoint(stream, sensors, writers, tracking, batch, t, k, ckpt, report) -> None:
    """Flush the tracking frames, then each event file with the state to resume from (left last)."""
    tracking.append(batch)
    sim_state = stream.sim.state(_STATE_SPEC)
    tracking.checkpoint(sim_state)
    common = {
        "ckpt": np.array(ckpt),
        "t": np.array(t),
        "steps_done": np.array(k),
        "sim": sim_state,
        "renders_total": np.array(report.total_renders),
        "events_total": np.array(report.total_events),
    }
    for sensor, writer in reversed(list(zip(sensors, writers, strict=True))):
        pixel = {f"pixel_{name}": value for name, value in sensor.state_dict().items()}
        writer.checkpoint({**common, **pixel})
