"""``etsim demo``: the main job on the bundled default scene.

Until the closed-loop VO evaluation exists, it streams the default scene to events (``etsim
simulate``) and draws some of them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.cli import simulate_cmd
from etsim.scene.library import DEFAULT_SCENE
from etsim.viz.contact_sheet import write_png
from etsim.viz.event_sheet import event_sheet


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``demo`` subcommand."""
    p = sub.add_parser("demo", help=f"simulate events of the default scene ({DEFAULT_SCENE}) and draw them")
    p.add_argument("--seconds", type=float, default=0.5, help="sim seconds (default 0.5)")
    p.add_argument("--out", type=Path, default=Path("out/demo"))
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> None:
    """Simulate the default scene with the default sensor and write a picture of its events."""
    simulate_cmd.run(
        argparse.Namespace(
            scene=DEFAULT_SCENE,
            seconds=args.seconds,
            config="default",
            seed=0,
            scene_seed=None,
            tracking_rate=240.0,
            bound_px=0.5,
            max_rate=20000.0,
            gray=False,
            out=args.out,
        )
    )
    path = write_png(args.out / "events.png", event_sheet(args.out / "events.h5", args.out / "tracking.h5"))
    print(f"wrote {path}")
