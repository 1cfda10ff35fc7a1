"""``etsim scene generate`` (a procedural spec from a seed) and ``etsim scene preview`` (a contact sheet)."""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.cli.arg_types import positive_int, seed_int
from etsim.errors import EtsimError
from etsim.files import check_writable

#: Tallest PNG libpng writes (its default user limit on either side, which OpenCV keeps).
PNG_MAX_SIDE = 1_000_000


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``scene generate`` and ``scene preview``."""
    p = sub.add_parser("scene", help="generate or preview scenes")
    scene_sub = p.add_subparsers(dest="scene_command", required=True)
    g = scene_sub.add_parser("generate", help="write a procedural scene spec (YAML) from a seed")
    g.add_argument("--seed", type=seed_int, required=True)
    g.add_argument("--kind", choices=("room", "tabletop", "outdoor", "objects"), default="room")
    g.add_argument("--name", default=None, help="scene name (default KIND_SEED)")
    g.add_argument("--out", type=Path, required=True, help="output .yaml file")
    g.set_defaults(run=run_generate)
    v = scene_sub.add_parser("preview", help="render a contact sheet: RGB, depth, segmentation over time")
    v.add_argument("scene", help="a bundled scene name, a scene .yaml, or an MJCF .xml")
    v.add_argument("--times", type=positive_int, default=4, help="number of times along one trajectory loop")
    v.add_argument("--out", type=Path, required=True, help="output .png file")
    v.set_defaults(run=run_preview)


def run_generate(args: argparse.Namespace) -> None:
    """Write the spec of a generated scene."""
    from etsim.config import dump_yaml
    from etsim.files import write_text_atomic
    from etsim.scene.generate import generate_scene

    check_writable(args.out, "--out")
    spec = generate_scene(args.seed, args.kind, name=args.name)
    path = write_text_atomic(args.out, dump_yaml(spec))
    print(f"wrote {path} ({spec.kind}, {len(spec.objects)} objects, seed {spec.seed})")


def run_preview(args: argparse.Namespace) -> None:
    """Render the contact sheet and write it; a sheet that cannot be written fails before any render."""
    if args.out.suffix.lower() != ".png":
        raise EtsimError(f"--out {args.out}: the contact sheet is a PNG; name it .png")
    check_writable(args.out, "--out")
    import numpy as np

    from etsim.render.stream import FrameStream
    from etsim.scene import build_scene
    from etsim.scene.library import resolve_scene
    from etsim.viz.contact_sheet import contact_sheet, write_png

    scene = build_scene(resolve_scene(args.scene))
    if args.times * scene.height > PNG_MAX_SIDE:
        raise EtsimError(
            f"--times {args.times}: the contact sheet would be {args.times * scene.height:,} px tall "
            f"({scene.height} px a time), over PNG's {PNG_MAX_SIDE:,} (libpng's limit); "
            f"at most {PNG_MAX_SIDE // scene.height} times for this camera"
        )
    span = scene.trajectory.duration if np.isfinite(scene.trajectory.duration) else 10.0
    times = np.linspace(0.0, span, args.times, endpoint=False)
    with FrameStream(scene, segmentation=True) as stream:
        views = [(float(t), frame.left) for t, frame in zip(times, stream.frames(times), strict=True)]
    path = write_png(args.out, contact_sheet(views))
    print(f"wrote {path} ({len(views)} times over {span:.1f} s)")
