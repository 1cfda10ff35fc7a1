"""``etsim demo``: the main job, ``etsim eval vo`` on the bundled default scene with the shipped small model.

The E-TraMamba (``checkpoints/small_mono/model.pt``), KLT and oracle agents each fly one closed-loop
episode of ``--seconds`` in the default scene with the default sensor (346 x 260 mono+depth, 240 Hz);
the table is printed and every file of ``etsim eval vo`` lands in ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.cli import eval_vo_cmd
from etsim.cli.arg_types import positive_float
from etsim.cli.defaults import DEFAULT_SCENE

#: Sim seconds per agent: a few minutes on the 2-core CPU for the three agents.
DEMO_SECONDS = 4.0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``demo`` subcommand."""
    p = sub.add_parser(
        "demo",
        help=f"closed-loop VO of E-TraMamba, KLT and the oracle in the default scene ({DEFAULT_SCENE})",
    )
    p.add_argument(
        "--seconds", type=positive_float, default=DEMO_SECONDS, help=f"sim seconds (default {DEMO_SECONDS})"
    )
    p.add_argument(
        "--checkpoint", type=Path, help="E-TraMamba model (default: checkpoints/small_mono/model.pt)"
    )
    p.add_argument("--out", type=Path, default=Path("out/demo"))
    p.add_argument("--threads", type=int, help="CPU threads for torch and numba (default: one per core)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> None:
    """``etsim eval vo --agents etramamba,klt,oracle --scenes <default> --episodes 1`` and its table.

    The options go through ``eval vo``'s own parser, so every option it adds later has its default here.
    """
    argv = ["--agents", "etramamba,klt,oracle", "--scenes", DEFAULT_SCENE, "--episodes", "1"]
    argv += ["--seconds", str(args.seconds), "--out", str(args.out)]
    if args.checkpoint is not None:
        argv += ["--checkpoint", str(args.checkpoint)]
    if args.threads is not None:
        argv += ["--threads", str(args.threads)]
    eval_vo_cmd.run_vo(eval_vo_cmd.parse_vo_args(argv))
