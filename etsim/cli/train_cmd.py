"""``etsim train --config CFG | --recipe NAME [--out DIR] [--resume]``: train E-TraMamba, one run or a recipe.

One process, or under torchrun; a recipe runs its stages in order (etsim.train.recipe).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.cli.defaults import TRAIN_OUT
from etsim.resources import data_dir


def _names(kind: str) -> str:
    """The bundled presets of ``configs/<kind>/``, listed from the folder without importing the configs."""
    return ", ".join(sorted(p.stem for p in (data_dir("configs") / kind).glob("*.yaml")))


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``train``."""
    p = sub.add_parser("train", help="train the tracker on a generated dataset")
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--config", help=f"a training config YAML or a preset ({_names('train')})")
    what.add_argument(
        "--recipe",
        help=f"a recipe YAML or a bundled recipe ({_names('recipes')}): its stages in order, each from the "
        "one before; finished stages are skipped and a stopped one resumes",
    )
    p.add_argument(
        "--out",
        type=Path,
        help=f"run directory (default: {TRAIN_OUT}/<config name>); with --recipe, the folder of the stages' "
        f"run directories (default: {TRAIN_OUT})",
    )
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> None:
    """Train and print where the model went."""
    from etsim.errors import EtsimError
    from etsim.train.config import load_train_config
    from etsim.train.recipe import run_recipe
    from etsim.train.trainer import train

    if args.recipe is not None:
        if args.resume:
            raise EtsimError("--resume applies to --config: a --recipe rerun resumes by itself")
        model = run_recipe(args.recipe, args.out or TRAIN_OUT)
        print(f"model: {model}; rerun the same command to continue after a stop")
        return
    cfg = load_train_config(args.config)
    out = args.out or TRAIN_OUT / Path(args.config).stem
    model = train(cfg, out, resume=args.resume)
    print(f"model: {model}; metrics: {out / 'metrics.csv'}; resume with --resume --out {out}")
