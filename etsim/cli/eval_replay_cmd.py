"""``etsim eval replay RUN [--config ENV_YAML] [--out OUT]``: a run's logged features through a VO config."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from etsim.errors import EtsimError

if TYPE_CHECKING:
    from etsim.vo.odometry import OdometryConfig


def add_parser(actions: argparse._SubParsersAction) -> None:
    """Register ``eval replay`` under the ``eval`` command's actions."""
    r = actions.add_parser(
        "replay", help="an `eval vo` run's logged features through the VO again, with other settings"
    )
    r.add_argument("run_dir", metavar="RUN", type=Path, help="a folder `etsim eval vo --out` wrote")
    r.add_argument(
        "--config",
        type=Path,
        help="env config YAML whose `odometry` section to replay (default: the run's own, RUN/results.json)",
    )
    r.add_argument("--out", type=Path, help="where replay.json and table.md go (default: RUN/replay)")
    r.set_defaults(run=run_replay)


def run_replay(args: argparse.Namespace) -> dict[str, Any]:
    """Replay, write replay.json and table.md, print the table; return the results."""
    from etsim.envs.config import load_env_config
    from etsim.envs.replay import replay_run, replay_table
    from etsim.files import write_text_atomic

    if not args.run_dir.is_dir():
        raise EtsimError(f"{args.run_dir}: no such folder (an `etsim eval vo --out` folder to replay)")
    odometry = load_env_config(args.config).odometry if args.config else _run_odometry(args.run_dir)
    results = replay_run(args.run_dir, odometry)
    results["odometry"] = odometry.model_dump(mode="json")
    out = args.out if args.out is not None else args.run_dir / "replay"
    table = replay_table(results)
    write_text_atomic(out / "replay.json", json.dumps(results, indent=2) + "\n")
    write_text_atomic(out / "table.md", table)
    print(table, end="")
    print(f"wrote {out / 'replay.json'} and table.md")
    return results


def _run_odometry(run_dir: Path) -> OdometryConfig:
    """The VO settings the run was made with: ``config.odometry`` of its ``results.json``."""
    from etsim.envs.config import load_env_config

    path = run_dir / "results.json"
    try:
        config = json.loads(path.read_text())["config"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise EtsimError(f"{path}: no env config to replay ({err!r}); pass --config") from None
    return load_env_config(config).odometry
