"""Frames/s and events/s of the pixel model's two CPU paths, side by side, and of its per-pixel reference.

Frames: the bundled ``office`` scene (textured, camera moving at up to ~500 px/s) rendered at 1 kHz
from t = 1 s and kept in memory, so only the pixel model is timed (after two untimed frames that
load its compiled kernels). Each preset runs both implementations of a frame
(:mod:`etsim.events.pixel_model`): ``fused``, one compiled pass per block of pixels (the CPU's
default), and ``torch``, the full-frame torch passes with the compiled walk (the CPU's path before
the fused pass; ``ETSIM_PIXEL_PASSES=torch`` selects it), interleaved ``--repeats`` times on the same
frames in the same process (the figure is each path's best run: the machine may be shared), and
checks that both give the same events (count, pixels, polarities; timestamps to ``max_dt_us``).
The reference (:mod:`etsim.events.reference`, the same model pixel by pixel) runs on the first few of
the same frames; the speed-up is the ratio of frames/s. Noise on: the ``default`` preset (v2e's CLI
defaults: 300 Hz low-pass, 0.5 ms dead time, leak and shot noise); noise off: the same without leak
and shot noise; ``default, no low-pass``: the default without the photoreceptor filter (what the
filter costs); ``clean``: no low-pass, no dead time, no noise.

Usage: python benchmarks/events.py [--frames 300] [--repeats 3] [--reference-frames 3]
[--sizes 346x260,640x480] [--json PATH]
Prints a JSON record (with the machine and its load) and a short table. Target on the 2-core CPU:
>= 300 frames/s and >= 5 M events/s at 346 x 260 with the default preset.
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
from etsim.events.pixel_model import PASSES, EventSimulator
from etsim.events.reference import ReferenceSimulator
from etsim.files import write_text_atomic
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


def run(model, grays: list[np.ndarray], times: np.ndarray) -> tuple[float, np.ndarray]:
    """(frames/s, events) of ``model`` over the frames after the first (which only initialises)."""
    model.step(grays[0], float(times[0]))
    out = []
    t0 = time.perf_counter()
    for g, t in zip(grays[1:], times[1:], strict=True):
        out.append(model.step(g, float(t)))
    wall = time.perf_counter() - t0
    return (len(grays) - 1) / wall, np.concatenate(out)


def agreement(a: np.ndarray, b: np.ndarray) -> dict:
    """How two event streams agree: the same pixels and polarities, and by how much their times differ."""
    a, b = (e[np.lexsort((e["t"], e["x"], e["y"]))] for e in (a, b))
    same = len(a) == len(b) and all(np.array_equal(a[k], b[k]) for k in ("x", "y", "p"))
    dt = np.abs(a["t"] - b["t"]) if same else np.zeros(0)
    return {
        "same_pixels_and_polarities": same,
        "max_dt_us": int(dt.max()) if len(dt) else None,
        "share_same_t": round(float(np.mean(dt == 0)), 6) if len(dt) else None,
    }


def bench(width: int, height: int, n: int, n_ref: int, repeats: int) -> list[dict]:
    grays, times = frames(width, height, n)
    rows = []
    for name, cfg in presets().items():
        for passes in PASSES:  # loads the compiled kernels
            run(EventSimulator(height, width, cfg, seed=0, passes=passes), grays[:3], times[:3])
        fps = {p: [] for p in PASSES}
        events = {}
        for _ in range(repeats):  # interleaved, so that both see the same load
            for passes in PASSES:
                rate, events[passes] = run(
                    EventSimulator(height, width, cfg, seed=0, passes=passes), grays, times
                )
                fps[passes].append(rate)
        ref_fps, _ = run(
            ReferenceSimulator(height, width, cfg, seed=0), grays[: n_ref + 1], times[: n_ref + 1]
        )
        best = {p: max(v) for p, v in fps.items()}
        count = len(events["fused"])
        rows.append(
            {
                "width": width,
                "height": height,
                "preset": name,
                "frames": n - 1,
                "events_per_frame": round(count / (n - 1)),
                **{f"{p}_fps": round(best[p], 1) for p in PASSES},
                **{f"{p}_fps_runs": [round(v, 1) for v in fps[p]] for p in PASSES},
                **{f"{p}_Mev_s": round(best[p] * count / (n - 1) / 1e6, 2) for p in PASSES},
                "fused_over_torch": round(best["fused"] / best["torch"], 2),
                "fused_events": count,
                "torch_events": len(events["torch"]),
                **agreement(events["fused"], events["torch"]),
                "reference_frames": n_ref,
                "reference_fps": round(ref_fps, 3),
                "speedup_over_reference": round(best["fused"] / ref_fps),
            }
        )
    return rows


def size(text: str) -> tuple[int, int]:
    """``WxH`` as (width, height)."""
    w, h = text.lower().split("x")
    return int(w), int(h)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3, help="interleaved timed runs of each path (best)")
    parser.add_argument("--reference-frames", type=int, default=3)
    parser.add_argument("--sizes", default="346x260,640x480", help="comma-separated WxH")
    parser.add_argument("--json", help="also write the JSON record here (atomically)")
    args = parser.parse_args()
    if args.frames < 4 or args.repeats < 1 or args.reference_frames < 1:
        parser.error("need --frames >= 4, --repeats >= 1 and --reference-frames >= 1")
    load_before = os.getloadavg()[0]
    sizes = [size(s) for s in args.sizes.split(",") if s.strip()]
    rows = [r for w, h in sizes for r in bench(w, h, args.frames, args.reference_frames, args.repeats)]
    record = {
        "benchmark": "events",
        "frame_rate_hz": RATE_HZ,
        "repeats": args.repeats,
        "machine": machine(),
        "load_average_1min": {"before": load_before, "after": os.getloadavg()[0]},
        "results": rows,
    }
    print(json.dumps(record, indent=2))
    if args.json:
        write_text_atomic(args.json, json.dumps(record, indent=2))
    print(
        f"\nbest of {args.repeats} interleaved runs per path; load {load_before:.1f} -> "
        f"{record['load_average_1min']['after']:.1f}"
    )
    print(
        f"{'resolution':>10} | {'preset':<20} | {'ev/frame':>8} | {'fused fps':>9} | {'torch fps':>9} | "
        f"{'x':>5} | {'fused Mev/s':>11} | {'same events (max dt us)':<23} | {'reference fps':>13}"
    )
    for r in rows:
        same = f"{'yes' if r['same_pixels_and_polarities'] else 'NO'} ({r['max_dt_us']})"
        print(
            f"{r['width']:>4} x {r['height']:<3} | {r['preset']:<20} | {r['events_per_frame']:>8} | "
            f"{r['fused_fps']:>9} | {r['torch_fps']:>9} | {r['fused_over_torch']:>5} | "
            f"{r['fused_Mev_s']:>11} | "
            f"{same:<23} | {r['reference_fps']:>13}"
        )
    main_row = rows[0]
    met = main_row["fused_fps"] >= 300 and main_row["fused_Mev_s"] >= 5
    print(
        f"\ntarget >= 300 frames/s and >= 5 M events/s at {main_row['width']} x {main_row['height']}, "
        "default preset:",
        "met" if met else "NOT met",
    )


if __name__ == "__main__":
    main()
