"""``etsim eval tracking --dataset DIR --split test --methods a,b,... --out OUT``: score trackers."""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
from typing import TYPE_CHECKING

from etsim.cli import eval_replay_cmd, eval_vo_cmd
from etsim.cli.arg_types import positive_int

if TYPE_CHECKING:
    from etsim.eval.tracking_eval import SequenceInputs


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``eval`` and its ``tracking`` action."""
    p = sub.add_parser("eval", help="evaluate trackers")
    actions = p.add_subparsers(dest="action", required=True)
    t = actions.add_parser("tracking", help="trackers on a dataset split: predictions, results, table, plots")
    t.add_argument("--dataset", type=Path, required=True, help="a folder of `etsim dataset generate`")
    t.add_argument("--split", default="test")
    t.add_argument(
        "--methods",
        default="zero,constvel,klt,klt+depth,klt+stereo",
        help="comma-separated: zero, constvel, klt, each also as +depth or +stereo; etramamba and "
        "transformer (each --checkpoint of that backbone, named <family>+depth or <family>+stereo), and "
        "<family>:map / <family>:match (its mono+depth / stereo checkpoints with 3D from the depth map / "
        "the stereo match at the model's pixels)",
    )
    t.add_argument(
        "--checkpoint",
        type=Path,
        action="append",
        default=[],
        help="a trained model (repeatable); default with etramamba: the shipped checkpoints/small_*/model.pt",
    )
    t.add_argument(
        "--ablation",
        action="store_true",
        help="every --checkpoint is a row of its own (named by its run directory); writes ablation.md",
    )
    t.add_argument(
        "--streaming",
        action="store_true",
        help="score the learned trackers on what step() returns at each step, as a closed-loop agent "
        "gets it, not on the offline track()",
    )
    t.add_argument(
        "--compare-to",
        action="append",
        default=[],
        metavar="METHOD",
        help="a method of --methods (repeatable) every other method is paired with, sequence by sequence: "
        "mean difference, 95%% bootstrap interval, wins/ties/losses (results.json 'comparisons', table.md)",
    )
    t.add_argument(
        "--workers",
        type=positive_int,
        default=1,
        help="sequences in parallel processes (default 1); the same results as one process at --threads",
    )
    t.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help="run the sequences on the Ray cluster at ADDRESS ('local' starts one on this machine)",
    )
    t.add_argument(
        "--threads",
        type=positive_int,
        help="CPU threads for torch and numba per sequence (default: theirs, one per core; 1 with "
        "--workers or --ray); scores depend on it at float rounding (etsim.threads)",
    )
    t.add_argument("--out", type=Path, required=True)
    t.set_defaults(run=run_tracking)
    eval_vo_cmd.add_parser(actions)
    eval_replay_cmd.add_parser(actions)


def _draw(out: Path, seq: SequenceInputs, preds: dict[str, dict]) -> None:
    """One PNG of the sequence's tracks: GT and every method's (module-level: it pickles for workers)."""
    from etsim.viz.contact_sheet import write_png
    from etsim.viz.track_plot import track_plot

    image = track_plot(seq.ref_gray, seq.gt_xy, {m: p["xy"] for m, p in preds.items()})
    write_png(out / "plots" / f"{seq.id}.png", image)


def run_tracking(args: argparse.Namespace) -> None:
    """Evaluate (one PNG of tracks per sequence as it goes), write table.md and print it."""
    from agents.etramamba import default_checkpoint
    from etsim.data.manifest import load_manifest
    from etsim.eval.tables import ablation_table, comparison_table, motion_table, results_table
    from etsim.eval.tracking_eval import evaluate
    from etsim.files import write_text_atomic

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]

    checkpoints = args.checkpoint
    if not checkpoints and any(m.partition(":")[0] == "etramamba" for m in methods):  # the shipped ones
        checkpoints = [default_checkpoint(stereo=False), default_checkpoint(stereo=True)]
    results = evaluate(
        args.dataset,
        args.split,
        methods,
        args.out,
        functools.partial(_draw, args.out),
        checkpoints=checkpoints,
        ablation=args.ablation,
        streaming=args.streaming,
        compare_to=args.compare_to,
        workers=args.workers,
        ray_address=args.ray,
        threads=args.threads,
    )
    label = load_manifest(args.dataset)["name"]
    table = results_table(results, label) + "\n" + motion_table(results, label)
    if args.compare_to:
        table += "\n" + comparison_table(results, label)
    write_text_atomic(args.out / "table.md", table)
    if args.ablation:
        ablation = ablation_table(results, label)
        write_text_atomic(args.out / "ablation.md", ablation)
        table += "\n" + ablation
    print(table)
    print(f"wrote {args.out / 'results.json'}, {args.out / 'table.md'}, predictions/ and plots/")
