"""Dataset generation throughput: sequences per minute, one worker against two, same config and run.

Each scene is simulated (adaptive-rate render, events of both cameras, tracking-rate depth and
gray), tracked and selected by Algorithm 1; the two runs write separate folders and must produce the
same manifest (the work is deterministic per scene seed), so only the wall time may differ.

Usage: python benchmarks/dataset.py [--config ci] [--scenes N]
Prints a JSON record (with the machine) and a short table.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import tempfile
import time
from pathlib import Path

from machine import machine

from etsim.data.config import load_dataset_config
from etsim.data.generate import generate_dataset


def run(cfg, workers: int, out: Path) -> dict:
    t0 = time.perf_counter()
    manifest = json.loads(generate_dataset(cfg, out, workers=workers, progress=False).read_text())
    wall = time.perf_counter() - t0
    n = len(manifest["sequences"])
    return {
        "workers": workers,
        "scenes": len(manifest["scenes"]),
        "sequences": n,
        "sim_seconds": cfg.seconds * cfg.n_scenes,
        "wall_s": round(wall, 1),
        "sequences_per_min": round(60 * n / wall, 1),
        "sim_seconds_per_wall_min": round(60 * cfg.seconds * cfg.n_scenes / wall, 2),
        "manifest": manifest,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="ci")
    parser.add_argument("--scenes", type=int, default=4, help="scenes (train) per run")
    args = parser.parse_args()
    cfg = load_dataset_config(args.config).model_copy(update={"train_scenes": args.scenes, "test_scenes": 0})
    with tempfile.TemporaryDirectory() as tmp:
        rows = [run(cfg, w, Path(tmp) / f"w{w}") for w in (1, 2)]
    same = rows[0].pop("manifest")["sequences"] == rows[1].pop("manifest")["sequences"]
    record = {
        "benchmark": "dataset",
        "config": args.config,
        "size": f"{cfg.width}x{cfg.height} {cfg.camera}",
        "machine": machine(),
        "same_output": same,
        "results": rows,
    }
    print(json.dumps(record, indent=2))
    head = f"{'workers':>7} | {'scenes':>6} | {'sequences':>9} | {'wall s':>7} | {'seq/min':>7}"
    print(f"\n{head} | sim s per wall min")
    for r in rows:
        print(
            f"{r['workers']:>7} | {r['scenes']:>6} | {r['sequences']:>9} | {r['wall_s']:>7} | "
            f"{r['sequences_per_min']:>7} | {r['sim_seconds_per_wall_min']:>6}"
        )
    print(f"\nidentical sequences with 1 and 2 workers: {same}")


if __name__ == "__main__":
    main()
