"""``etsim simulate SCENE --seconds S --out DIR``: scene -> adaptive-rate render -> events, streamed."""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.cli.arg_types import positive_float, seed_int
from etsim.cli.render_cmd import check_ticks, scene_for
from etsim.errors import EtsimError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``simulate`` subcommand."""
    p = sub.add_parser(
        "simulate", help="stream a scene to DIR/events.h5 (+ events_right.h5) and DIR/tracking.h5"
    )
    p.add_argument("scene", help="a bundled scene name, a scene .yaml, or an MJCF .xml")
    p.add_argument("--seconds", type=positive_float, required=True, help="sim seconds")
    p.add_argument(
        "--config", default="default", help="event preset (clean, default, noisy, train) or a YAML file"
    )
    p.add_argument("--seed", type=seed_int, default=0, help="seed of the sensor's mismatch and noise")
    p.add_argument(
        "--scene-seed",
        type=seed_int,
        default=None,
        help="domain-randomise textures, lights, motion with this seed",
    )
    p.add_argument(
        "--tracking-rate", type=positive_float, default=240.0, help="Hz of poses and depth (default 240)"
    )
    p.add_argument(
        "--bound-px", type=positive_float, default=0.5, help="largest image motion between renders (px)"
    )
    p.add_argument(
        "--max-rate",
        type=positive_float,
        default=20000.0,
        help="render rate ceiling in Hz, at least --tracking-rate (default 20000)",
    )
    p.add_argument("--gray", action="store_true", help="also store gray images at the tracking rate")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> None:
    """Simulate and print a summary of what was written and how fast."""
    check_ticks(args.seconds, args.tracking_rate, "--tracking-rate")
    if args.max_rate < args.tracking_rate:
        raise EtsimError(
            f"--max-rate {args.max_rate:g} is below --tracking-rate {args.tracking_rate:g}: every tracking "
            "step is a render, so the render rate ceiling must be at least the tracking rate"
        )
    from etsim.config import dump_yaml
    from etsim.events.config import load_event_config
    from etsim.events.simulate import SimulateJob, simulate
    from etsim.scene import build_scene

    spec = scene_for(args.scene, args.scene_seed)
    job = SimulateJob(
        scene_yaml=dump_yaml(spec),
        scene_name=spec.name,
        seconds=args.seconds,
        config=load_event_config(args.config),
        seed=args.seed,
        tracking_rate=args.tracking_rate,
        bound_px=args.bound_px,
        min_rate_hz=args.tracking_rate,
        max_rate_hz=args.max_rate,
        gray=args.gray,
    )
    report = simulate(build_scene(spec), job, args.out)
    for path in report.paths:
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    span = args.seconds - report.resumed_s  # what this run simulated
    resumed = f"resumed at {report.resumed_s:.3f} s: " if report.resumed_s > 0 else ""
    print(
        f"{resumed}{report.renders} renders ({report.renders / span:.0f} Hz mean), {report.events} events, "
        f"{report.wall_s:.1f} s wall ({report.wall_s / span:.1f} s per sim second)"
    )
