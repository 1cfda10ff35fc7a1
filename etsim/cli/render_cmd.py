"""``etsim render SCENE --seconds S [--rate HZ] [--seed N] --out DIR``: write ``DIR/frames.h5``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from etsim.cli.arg_types import positive_float, seed_int

if TYPE_CHECKING:
    from etsim.scene import SceneSpec


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``render`` subcommand."""
    p = sub.add_parser("render", help="render a scene to DIR/frames.h5 (gray, metric depth, poses)")
    p.add_argument("scene", help="a bundled scene name, a scene .yaml, or an MJCF .xml")
    p.add_argument("--seconds", type=positive_float, required=True, help="sim seconds to render")
    p.add_argument(
        "--rate", type=positive_float, default=1000.0, help="render rate in Hz of sim time (default 1000)"
    )
    p.add_argument(
        "--seed",
        type=seed_int,
        default=None,
        help="domain-randomise textures, lights, motion with this seed",
    )
    p.add_argument("--rgb", action="store_true", help="also store /rgb")
    p.add_argument("--segmentation", action="store_true", help="also store /geom_id and /body_id")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.set_defaults(run=run)


def scene_for(ref: str, seed: int | None) -> SceneSpec:
    """The scene ``ref`` names, domain-randomised when a seed is given."""
    from etsim.scene.library import resolve_scene
    from etsim.scene.randomize import randomize

    spec = resolve_scene(ref)
    return spec if seed is None else randomize(spec, seed)


def check_ticks(seconds: float, rate: float, rate_option: str) -> None:
    """Refuse a run of more ticks than a run may have, naming the two options, before any work."""
    from etsim.errors import ConfigError, EtsimError
    from etsim.render.stream import tick_count

    try:
        tick_count(seconds, rate)
    except ConfigError as err:
        raise EtsimError(f"--seconds {seconds:g} {rate_option} {rate:g}: {err}") from None


def run(args: argparse.Namespace) -> None:
    """Render and report what was written."""
    check_ticks(args.seconds, args.rate, "--rate")
    from etsim.config import dump_yaml
    from etsim.render.frames_file import FramesJob, write_frames
    from etsim.render.stream import FrameStream
    from etsim.scene import build_scene

    spec = scene_for(args.scene, args.seed)
    job = FramesJob(
        scene_yaml=dump_yaml(spec),
        scene_name=spec.name,
        seconds=args.seconds,
        rate=args.rate,
        seed=spec.seed,
        rgb=args.rgb,
        segmentation=args.segmentation,
    )
    with FrameStream(build_scene(spec), segmentation=args.segmentation) as stream:
        path = write_frames(stream, job, args.out / "frames.h5")
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
