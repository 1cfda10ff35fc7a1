"""``etsim events FRAMES_H5 [--config CFG] [--seed N] --out EVENTS_H5``: events from rendered frames."""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.cli.arg_types import seed_int


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``events`` subcommand."""
    p = sub.add_parser("events", help="turn a frames.h5 of `etsim render` into DSEC-style event files")
    p.add_argument("frames", type=Path, help="frames.h5 written by `etsim render`")
    p.add_argument(
        "--config", default="default", help="event preset (clean, default, noisy, train) or a YAML file"
    )
    p.add_argument("--seed", type=seed_int, default=0, help="seed of the sensor's mismatch and noise")
    p.add_argument("--out", type=Path, required=True, help="events .h5 (a stereo rig adds <name>_right.h5)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> None:
    """Simulate the events and report what was written."""
    from etsim.events.config import load_event_config
    from etsim.events.events_file import EventFile
    from etsim.events.from_frames import events_from_frames

    for path in events_from_frames(args.frames, load_event_config(args.config), args.seed, args.out):
        with EventFile(path) as f:
            rate = len(f) / max(f.duration_us * 1e-6, 1e-9)
            print(f"wrote {path}: {len(f)} events over {f.duration_us / 1e6:.3f} s ({rate / 1e6:.2f} Mev/s)")
