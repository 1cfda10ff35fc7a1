"""Kills a resumable writer at chosen file operations, resumes it, and reports what the files hold.

Run as ``python kill_driver.py WRITER WORK_DIR N_POINTS``. The driver imports once and counts the file
operations of a clean run (h5py writes, resizes, flushes and closes, renames, fsyncs). Then, for
``N_POINTS`` kill points spread evenly over that count, it forks a child that runs the job and SIGKILLs
itself just before that operation, and a second child that reruns the job to the end (the resume). It
prints one JSON line: the clean run's count and digests, and for each kill point whether the run was
really killed, the digest of every output file's values after the resume, the files left beside the
outputs, and how many finished checkpoint segments the resume found (0: it started afresh).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import h5py
import hdf5plugin  # noqa: F401
import numpy as np

_COUNT = {"n": 0, "kill_at": None}


def _counted(owner: object, name: str) -> None:
    """Wrap ``owner.name`` so that each call counts as one file operation and may be the one killed."""
    original = getattr(owner, name)

    def wrapper(*args, **kwargs):
        _COUNT["n"] += 1
        if _COUNT["n"] == _COUNT["kill_at"]:
            os.kill(os.getpid(), signal.SIGKILL)
        return original(*args, **kwargs)

    setattr(owner, name, wrapper)


# imported once here, before the hooks and the forks: each child runs the job on the same code
from etsim.config import dump_yaml  # noqa: E402
from etsim.events.config import load_event_config  # noqa: E402
from etsim.events.events_file import EventFileWriter  # noqa: E402
from etsim.events.simulate import SimulateJob, simulate  # noqa: E402
from etsim.events.types import make_events  # noqa: E402
from etsim.render.frames_file import FramesJob, write_frames  # noqa: E402
from etsim.render.stream import FrameStream  # noqa: E402
from etsim.scene import build_scene  # noqa: E402
from etsim.scene.generate import generate_scene  # noqa: E402

for _owner, _name in [
    (h5py.Dataset, "__setitem__"),
    (h5py.Dataset, "resize"),
    (h5py.File, "flush"),
    (h5py.File, "close"),
    (os, "replace"),
    (os, "fsync"),
]:
    _counted(_owner, _name)


def _events_job(out: Path) -> list[Path]:
    """Random sorted events through an EventFileWriter, checkpointed every 5 of 40 batches."""
    rng = np.random.default_rng(11)
    t = np.sort(rng.integers(0, 400_000, 30_000))
    ev = make_events(rng.integers(0, 64, len(t)), rng.integers(0, 48, len(t)), t, rng.random(len(t)) < 0.5)
    cuts = np.searchsorted(t, np.arange(0, 400_001, 10_000))
    w = EventFileWriter(
        out / "events.h5", width=64, height=48, attrs={"seed": 11}, job="kill", chunk_events=1000
    )
    start = int(w.resumed_state["next"]) if w.resumed_state is not None else 0
    with w:
        for i in range(start, 40):
            w.append(ev[cuts[i] : cuts[i + 1]], 10_000 * (i + 1))
            if (i + 1) % 5 == 0 and i + 1 < 40:
                w.checkpoint({"next": np.array(i + 1)})
        return [w.close(400_000)]


def _small_spec(kind: str):
    spec = generate_scene(2, kind)
    camera = spec.camera.model_copy(update={"width": 64, "height": 48, "mode": "stereo"})
    return spec.model_copy(update={"camera": camera})


def _frames_job(out: Path) -> list[Path]:
    """``etsim render`` of a small stereo scene with free bodies, checkpointed every 4 frames."""
    spec = _small_spec("objects")
    job = FramesJob(dump_yaml(spec), spec.name, seconds=0.05, rate=200.0, seed=0)
    with FrameStream(build_scene(spec)) as stream:
        return [write_frames(stream, job, out / "frames.h5", flush_every=4)]


def _simulate_job(out: Path) -> list[Path]:
    """``etsim simulate`` of a small stereo scene: two event files and the tracking file, checkpointed."""
    spec = _small_spec("objects")
    job = SimulateJob(dump_yaml(spec), spec.name, seconds=0.05, config=load_event_config("default"), seed=0)
    return simulate(build_scene(spec), job, out, checkpoint_steps=3).paths


JOBS = {"events": _events_job, "frames": _frames_job, "simulate": _simulate_job}


def values_digest(path: Path) -> str:
    """SHA-256 over every dataset's dtype, shape and values and every attribute, in name order."""
    h = hashlib.sha256()
    with h5py.File(path, "r") as f:
        items: list[tuple[str, object]] = [("/", f)]
        f.visititems(lambda name, obj: items.append((name, obj)))
        for name, obj in sorted(items, key=lambda item: item[0]):
            h.update(name.encode())
            for key in sorted(obj.attrs):
                h.update(f"{key}={obj.attrs[key]!r}".encode())
            if isinstance(obj, h5py.Dataset):
                data = np.ascontiguousarray(obj[()])
                h.update(f"{data.dtype}{data.shape}".encode() + data.tobytes())
    return h.hexdigest()


def _in_child(fn) -> int:
    """Run ``fn`` in a forked child; its exit status (negative: killed by that signal)."""
    pid = os.fork()
    if pid == 0:
        try:
            fn()
            os._exit(0)
        except BaseException:
            os._exit(1)
    _, status = os.waitpid(pid, 0)
    return -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)


def main() -> None:
    writer, work, n_points = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
    job = JOBS[writer]

    def run(out: Path, kill_at: int | None) -> None:
        _COUNT["n"], _COUNT["kill_at"] = 0, kill_at
        checkpoints = len(list(out.glob(".*.partial/0*.h5")))
        paths = job(out)
        _COUNT["kill_at"] = None
        (out / "ops.txt").write_text(str(_COUNT["n"]))
        (out / "checkpoints_found.txt").write_text(str(checkpoints))
        (out / "digests.json").write_text(json.dumps({p.name: values_digest(p) for p in paths}))

    clean = work / "clean"
    assert _in_child(lambda: run(clean, None)) == 0
    report = {
        "ops": int((clean / "ops.txt").read_text()),
        "clean": json.loads((clean / "digests.json").read_text()),
    }
    report["kills"] = []
    for kill_at in sorted({int(k) for k in np.linspace(1, report["ops"], n_points)}):
        out = work / f"kill{kill_at}"
        status = _in_child(lambda out=out, kill_at=kill_at: run(out, kill_at))
        resumed = _in_child(lambda out=out: run(out, None))
        digests = json.loads((out / "digests.json").read_text()) if resumed == 0 else None
        found = int((out / "checkpoints_found.txt").read_text()) if resumed == 0 else None
        leftovers = sorted(p.name for p in out.iterdir() if p.name.startswith(".")) if out.is_dir() else []
        report["kills"].append(
            {
                "at": kill_at,
                "killed": status == -signal.SIGKILL,
                "resumed": resumed,
                "digests": digests,
                "checkpoints_found": found,
                "leftovers": leftovers,
            }
        )
        shutil.rmtree(out, ignore_errors=True)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
