"""RGB+depth frames/s of the default scene: etsim's one-pass tick against mujoco.Renderer's two passes.

Both sides do the same work per tick (move the sim clock, render RGB and metric depth, convert RGB to
linear gray); only the rendering differs: one ``mjr_render`` + one ``mjr_readPixels`` of both buffers,
against ``mujoco.Renderer`` rendering once for RGB and once more for depth.

Usage: python benchmarks/render.py [--scene office] [--frames 300]
Prints a JSON record (with the machine) and a short table. Target on the 2-core CPU: >= 100 frames/s at
346 x 260 for etsim's full tick (sim update, render, gray and metric depth conversion).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # for the mujoco.Renderer baseline: before mujoco is imported

import argparse
import json
import time

import mujoco
from machine import machine

from etsim.render.frame import linear_gray
from etsim.render.stream import FrameStream
from etsim.scene import build_scene
from etsim.scene.library import resolve_scene


def _rate(fn, n: int) -> float:
    for _ in range(10):
        fn(0)
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return n / (time.perf_counter() - t0)


def bench(scene_name: str, width: int, height: int, n: int) -> dict:
    spec = resolve_scene(scene_name)
    spec = spec.model_copy(
        update={"camera": spec.camera.model_copy(update={"width": width, "height": height})}
    )
    scene = build_scene(spec)
    with FrameStream(scene) as stream:
        etsim_fps = _rate(lambda i: stream.render_at(i / 1000.0), n)
    stream = FrameStream(scene)  # a fresh clock for the baseline
    data = stream.sim.data
    renderer = mujoco.Renderer(scene.model, height, width)
    cam = scene.camera_ids[0]

    def two_pass(i: int) -> None:
        stream.sim.advance_to(i / 1000.0)
        renderer.update_scene(data, cam)
        renderer.disable_depth_rendering()
        linear_gray(renderer.render())
        renderer.enable_depth_rendering()
        renderer.render()

    baseline_fps = _rate(two_pass, n)
    renderer.close()
    return {
        "scene": scene_name,
        "width": width,
        "height": height,
        "frames": n,
        "etsim_tick_fps": round(etsim_fps, 1),
        "mujoco_renderer_rgb_depth_fps": round(baseline_fps, 1),
        "speedup": round(etsim_fps / baseline_fps, 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="office")
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args()
    rows = [bench(args.scene, w, h, args.frames) for w, h in ((346, 260), (640, 480))]
    print(json.dumps({"benchmark": "render", "machine": machine(), "results": rows}, indent=2))
    print(f"\n{'resolution':>10} | {'etsim tick fps':>14} | {'mujoco.Renderer fps':>19} | speedup")
    for r in rows:
        print(
            f"{r['width']:>4} x {r['height']:<3} | {r['etsim_tick_fps']:>14} | "
            f"{r['mujoco_renderer_rgb_depth_fps']:>19} | {r['speedup']:>6}x"
        )
    target = rows[0]["etsim_tick_fps"] >= 100
    print(f"\ntarget >= 100 RGB+depth frames/s at 346 x 260: {'met' if target else 'NOT met'}")


if __name__ == "__main__":
    main()
