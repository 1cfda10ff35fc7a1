"""``etsim dataset generate|stats|check|export``: the EvD-style dataset on disk."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from etsim.cli.arg_types import positive_int
from etsim.errors import EtsimError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``dataset`` subcommand and its actions."""
    p = sub.add_parser("dataset", help="generate, describe and check EvD-style datasets")
    actions = p.add_subparsers(dest="action", required=True)
    g = actions.add_parser("generate", help="generate (or resume) a dataset from a config")
    g.add_argument(
        "--config",
        required=True,
        help="ci, small, small_test, medium, medium2, evd, or a dataset config .yaml",
    )
    g.add_argument("--out", type=Path, required=True, help="dataset folder")
    g.add_argument("--workers", type=positive_int, default=1, help="scenes in parallel processes (default 1)")
    g.add_argument(
        "--ray", default=None, metavar="ADDRESS", help="run the scenes on Ray ('local' starts one)"
    )
    g.set_defaults(run=run_generate)
    s = actions.add_parser("stats", help="the paper's statistics of a dataset, beside the paper's figures")
    s.add_argument("dir", type=Path)
    s.set_defaults(run=run_stats)
    c = actions.add_parser("check", help="verify checksums and shapes; name every broken file")
    c.add_argument("dir", type=Path)
    c.set_defaults(run=run_check)
    e = actions.add_parser("export", help="write one sequence as PointOdyssey's anno.npz")
    e.add_argument("dir", type=Path)
    e.add_argument("sequence", help="sequence id, <scene>/<key> (see manifest.json)")
    e.add_argument("--out", type=Path, required=True, help="output .npz")
    e.set_defaults(run=run_export)


def run_generate(args: argparse.Namespace) -> None:
    """Generate the missing scenes, then print what the dataset holds."""
    from etsim.data.config import load_dataset_config
    from etsim.data.generate import generate_dataset

    cfg = load_dataset_config(args.config)
    start = time.perf_counter()
    path = generate_dataset(cfg, args.out, workers=args.workers, ray_address=args.ray)
    manifest = json.loads(path.read_text())
    n = len(manifest["sequences"])
    minutes = (time.perf_counter() - start) / 60
    print(f"wrote {path}: {len(manifest['scenes'])} scenes, {n} sequences ({minutes:.1f} min this run)")


def run_stats(args: argparse.Namespace) -> None:
    """Print the statistics table."""
    from etsim.data.inspect import dataset_stats, format_stats

    print(format_stats(dataset_stats(args.dir)))


def run_check(args: argparse.Namespace) -> None:
    """Report every broken file, or that all are sound."""
    from etsim.data.inspect import check_dataset

    problems = check_dataset(args.dir)
    if problems:
        raise EtsimError(f"{args.dir}: {len(problems)} problem(s):\n" + "\n".join(problems))
    print(f"{args.dir}: every scene file matches its checksum and every sequence reads with the right shapes")


def run_export(args: argparse.Namespace) -> None:
    """Export one sequence."""
    from etsim.data.export import export_anno

    print(f"wrote {export_anno(args.dir, args.sequence, args.out)}")
