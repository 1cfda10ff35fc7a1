"""``etsim train --config CFG [--out DIR] [--resume]``: train E-TraMamba (one process, or under torchrun)."""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.resources import data_dir


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``train``."""
    presets = sorted(p.stem for p in (data_dir("configs") / "train").glob("*.yaml"))
    p = sub.add_parser("train", help="train the tracker on a generated dataset")
    p.add_argument(
        "--config", required=True, help=f"a training config YAML or a preset ({', '.join(presets)})"
    )
    p.add_argument("--out", type=Path, help="run directory (default: out/train/<config name>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> None:
    """Train and print where the model went."""
    from etsim.train.config import load_train_config
    from etsim.train.trainer import train

    cfg = load_train_config(args.config)
    out = args.out or Path("out/train") / Path(args.config).stem
    model = train(cfg, out, resume=args.resume)
    print(f"model: {model}; metrics: {out / 'metrics.csv'}; resume with --resume --out {out}")
