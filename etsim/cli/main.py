"""Entry point of the ``etsim`` command: builds the parser from each command module and dispatches."""

from __future__ import annotations

import argparse
import sys

from etsim.cli import (
    dataset_cmd,
    demo_cmd,
    eval_cmd,
    events_cmd,
    render_cmd,
    scene_cmd,
    simulate_cmd,
    train_cmd,
    view_cmd,
)
from etsim.errors import EtsimError
from etsim.process import setup_process

_COMMANDS = (
    scene_cmd,
    render_cmd,
    events_cmd,
    simulate_cmd,
    dataset_cmd,
    train_cmd,
    eval_cmd,
    view_cmd,
    demo_cmd,
)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (each command module adds its own subcommand)."""
    parser = argparse.ArgumentParser(prog="etsim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for module in _COMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; an etsim error prints one clear message and exits with status 2.

    So does an error of the file system (an ``--out`` under an existing file, a folder where a file goes,
    no permission, a full disk): its path and reason, not a traceback; what a resumable job had written
    stays for its rerun. The process settings of :func:`etsim.setup_process` come first, before any
    torch or OpenCV kernel runs.
    """
    setup_process()
    args = build_parser().parse_args(argv)
    try:
        args.run(args)
    except EtsimError as err:
        print(f"etsim: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        where = f"{err.filename}: " if err.filename is not None else ""
        print(f"etsim: error: {where}{err.strerror or err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
