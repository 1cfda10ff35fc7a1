"""Frames/s and events/s of the pixel model against its per-pixel NumPy reference, on the same frames.

Frames: the bundled ``office`` scene (textured, camera moving at up to ~500 px/s) rendered at 1 kHz
from t = 1 s and kept in memory, so only the pixel model is timed (after two untimed frames that
load its compiled walk). The reference
(:mod:`etsim.events.reference`, the same model pixel by pixel) runs on the first few of the same
frames; the speed-up is the ratio of frames/s. Noise on: the ``default`` preset (v2e's CLI defaults:
300 Hz low-pass, 0.5 ms dead time, leak and shot noise); noise off: the same without leak and shot
noise; ``default, no low-pass``: the default without the photoreceptor filter (what the filter costs);
``clean``: no low-pass, no dead time, no noise.

Usage: python benchmarks/events.py [--frames 300] [--reference-frames 3]
Prints a JSON record (with the machine) and a short table. Target on the 2-core CPU: >= 300 frames/s
and >= 5 M events/s at 346 x 260 with the default preset.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import time

import numpy as np
from machine import machine

from etsim.events.config import load_event_config
from etsim.events.pixel_model import EventSimulator
from etsim.events.reference import ReferenceSimulator
from etsim.render.stream import FrameStream
from etsim.scene import build_scene
from etsim.scene.library import resolve_scene

RATE_HZ = 1000.0


def frames(width: int, height: int, n: int) -> tuple[list[np.ndarray], np.ndarray]:
    """``n`` linear gray frames of ``office`` at ``width`` x ``height``, 1 kHz from t = 1 s."""
    spec = resolve_scene("office")
    spec = spec.model_copy(
        update={"camera": spec.camera.model_copy(update={"width": width, "height": height})}
    )
    times = 1.0 + np.arange(n) / RATE_HZ
    with FrameStream(build_scene(spec)) as stream:
        return [f.left.gray for f in stream.frames(times)], times


def presets() -> dict:
    default = load_event_config("default")
    return {
        "default (noise on)": default,
        "default, noise off": default.model_copy(update={"leak_rate_hz": 0.0, "shot_noise_rate_hz": 0.0}),
        "default, no low-pass": default.model_copy(update={"cutoff_hz": 0.0}),
        "clean": load_event_config("clean"),
    }


def run(model, grays: list[np.ndarray], times: np.ndarray) -> tuple[float, float, int]:
    """(frames/s, events/s, events) of ``model`` over the frames after the first (which only initialises)."""
    model.step(grays[0], float(times[0]))
    n = 0
    t0 = time.perf_counter()
    for g, t in zip(grays[1:], times[1:], strict=True):
        n += len(model.step(g, float(t)))
    wall = time.perf_counter() - t0
    return (len(grays) - 1) / wall, n / wall, n


def bench(width: int, height: int, n: int, n_ref: int) -> list[dict]:
    grays, times = frames(width, height, n)
    rows = []
    for name, cfg in presets().items():
        run(EventSimulator(height, width, cfg, seed=0), grays[:3], times[:3])  # loads the compiled walk
        fps, eps, count = run(EventSimulator(height, width, cfg, seed=0), grays, times)
        ref_fps, ref_eps, _ = run(
            ReferenceSimulator(height, width, cfg, seed=0), grays[: n_ref + 1], times[: n_ref + 1]
        )
        rows.append(
            {
                "width": width,
                "height": height,
                "preset": name,
                "frames": n - 1,
                "events_per_frame": round(count / (n - 1)),
                "fps": round(fps, 1),
                "Mev_s": round(eps / 1e6, 2),
                "reference_frames": n_ref,
                "reference_fps": round(ref_fps, 3),
                "reference_Mev_s": round(ref_eps / 1e6, 4),
                "speedup": round(fps / ref_fps),
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--reference-frames", type=int, default=3)
    args = parser.parse_args()
    rows = [r for w, h in ((346, 260), (640, 480)) for r in bench(w, h, args.frames, args.reference_frames)]
    record = {"benchmark": "events", "frame_rate_hz": RATE_HZ, "machine": machine(), "results": rows}
    print(json.dumps(record, indent=2))
    print(
        f"\n{'resolution':>10} | {'preset':<20} | {'ev/frame':>8} | {'frames/s':>8} | {'Mev/s':>6} | "
        f"{'reference fps':>13} | speed-up"
    )
    for r in rows:
        print(
            f"{r['width']:>4} x {r['height']:<3} | {r['preset']:<20} | {r['events_per_frame']:>8} | "
            f"{r['fps']:>8} | {r['Mev_s']:>6} | {r['reference_fps']:>13} | {r['speedup']:>6}x"
        )
    main_row = rows[0]
    met = main_row["fps"] >= 300 and main_row["Mev_s"] >= 5
    print(
        "\ntarget >= 300 frames/s and >= 5 M events/s at 346 x 260, default preset:",
        "met" if met else "NOT met",
    )


if __name__ == "__main__":
    main()
