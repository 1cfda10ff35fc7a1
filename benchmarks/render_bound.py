"""How much the adaptive render bound can loosen before the events change: counts and per-pixel agreement.

The pixel model interpolates log intensity linearly between two renders, so the render pacing decides
which brightness changes it sees: ``bound_px`` caps how far the fastest pixel moves between renders
(:mod:`etsim.events.stream`). Each bundled scene's camera path (and its moving bodies) runs for the same
sim seconds at each bound, with the same sensor seed; every bound's events are compared with the tightest
bound's (the reference): the event count ratio, and Pearson's r of per-pixel event counts over the whole
run and per tracking step (the time resolution the tracker's representations bin at; per polarity).
Also reported: renders per sim s and wall s per sim s of render + pixel model.

Usage: python benchmarks/render_bound.py [--scenes office,tabletop,yard,objects] [--bounds 0.5,1,2,4]
[--seconds 0.5] [--config clean] [--json PATH]. The ``clean`` preset has no noise, so any difference
comes from the pacing alone.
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
from etsim.events.stream import EventStream
from etsim.files import write_text_atomic
from etsim.render.stream import FrameStream, tick_times
from etsim.scene import build_scene
from etsim.scene.library import resolve_scene

TRACKING_RATE_HZ = 240.0


def run(scene_name: str, bound_px: float, seconds: float, config: str, size: tuple[int, int]) -> dict:
    """One scene at one bound: per-step per-pixel event counts per polarity, renders and wall time."""
    spec = resolve_scene(scene_name)
    camera = spec.camera.model_copy(update={"width": size[0], "height": size[1], "mode": "mono"})
    scene = build_scene(spec.model_copy(update={"camera": camera}))
    steps = tick_times(seconds, TRACKING_RATE_HZ)
    sensor = EventSimulator(scene.height, scene.width, load_event_config(config), seed=0)
    counts = np.zeros((len(steps), 2, scene.height, scene.width), np.int32)
    renders, t0 = 0, time.perf_counter()
    with FrameStream(scene, segmentation=bool(scene.moving) or scene.has_free_bodies) as stream:
        ticks = EventStream(stream, [sensor], bound_px=bound_px)
        for k, t_step in enumerate(steps):
            for tick in [ticks.start(float(t_step))] if k == 0 else ticks.until(float(t_step)):
                ev = tick.events[0]
                np.add.at(counts[k], (ev["p"].astype(int), ev["y"], ev["x"]), 1)
                renders += 1
    wall = time.perf_counter() - t0
    return {"counts": counts, "renders": renders, "wall_s": wall}


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's r of two count arrays (flattened)."""
    a, b = a.ravel().astype(np.float64), b.ravel().astype(np.float64)
    a, b = a - a.mean(), b - b.mean()
    return float((a @ b) / np.sqrt((a @ a) * (b @ b)))


def compare(ref: dict, run_: dict, seconds: float) -> dict:
    """One bound's agreement with the reference bound."""
    n_ref, n = int(ref["counts"].sum()), int(run_["counts"].sum())
    return {
        "events": n,
        "count_ratio": n / n_ref,
        "r_pixel_total": pearson(ref["counts"].sum(axis=(0, 1)), run_["counts"].sum(axis=(0, 1))),
        "r_pixel_per_step": pearson(ref["counts"], run_["counts"]),
        "renders_per_sim_s": run_["renders"] / seconds,
        "wall_s_per_sim_s": run_["wall_s"] / seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default="office,tabletop,yard,objects")
    parser.add_argument("--bounds", default="0.5,1,2,4", help="render bounds in px, the first the reference")
    parser.add_argument("--seconds", type=float, default=0.5)
    parser.add_argument("--config", default="clean", help="event preset or YAML")
    parser.add_argument("--width", type=int, default=346)
    parser.add_argument("--height", type=int, default=260)
    parser.add_argument("--json", help="also write the JSON record here (atomically)")
    args = parser.parse_args()
    bounds = [float(b) for b in args.bounds.split(",")]
    rows = []
    for scene in args.scenes.split(","):
        ref = run(scene, bounds[0], args.seconds, args.config, (args.width, args.height))
        for bound in bounds:
            result = (
                ref
                if bound == bounds[0]
                else run(scene, bound, args.seconds, args.config, (args.width, args.height))
            )
            rows.append({"scene": scene, "bound_px": bound, **compare(ref, result, args.seconds)})
    record = {
        "benchmark": "render_bound",
        "command": "python benchmarks/render_bound.py "
        + " ".join(
            f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items() if v is not None and k != "json"
        ),
        "machine": machine(),
        "reference_bound_px": bounds[0],
        "rows": rows,
    }
    text = json.dumps(record, indent=1)
    print(text)
    if args.json:
        write_text_atomic(args.json, text + "\n")
    print(
        "\n| scene | bound (px) | events | count ratio | r per pixel | r per pixel, step | renders / sim s |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['scene']} | {r['bound_px']:g} | {r['events']} | {r['count_ratio']:.4f} "
            f"| {r['r_pixel_total']:.4f} | {r['r_pixel_per_step']:.4f} | {r['renders_per_sim_s']:.0f} |"
        )


if __name__ == "__main__":
    main()
