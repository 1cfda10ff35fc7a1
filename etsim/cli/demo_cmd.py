"""``etsim demo``: the main job on the bundled default scene.

Until the closed-loop VO evaluation exists, it renders the default scene and a contact sheet of it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.cli import render_cmd, scene_cmd
from etsim.scene.library import DEFAULT_SCENE


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``demo`` subcommand."""
    p = sub.add_parser("demo", help=f"render the default scene ({DEFAULT_SCENE}) and a contact sheet of it")
    p.add_argument("--seconds", type=float, default=0.25, help="sim seconds at 1 kHz (~0.43 MB/frame)")
    p.add_argument("--out", type=Path, default=Path("out/demo"))
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> None:
    """Render frames and a preview of the default scene."""
    render_cmd.run(
        argparse.Namespace(
            scene=DEFAULT_SCENE,
            seconds=args.seconds,
            rate=1000.0,
            seed=None,
            rgb=False,
            segmentation=False,
            out=args.out,
        )
    )
    scene_cmd.run_preview(argparse.Namespace(scene=DEFAULT_SCENE, times=4, out=args.out / "preview.png"))
