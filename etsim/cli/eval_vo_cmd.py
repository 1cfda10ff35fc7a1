"""``etsim eval vo --agents a,b --scenes s,t --episodes N --seconds S --out OUT``: agents in closed-loop VO.

Writes what :func:`etsim.envs.evaluation.evaluate_vo` writes (``results.json``, ``table.md``, per episode
``gt.tum``, ``est.tum``, ``episode.npz``), plus ``OUT/trajectories.png`` (top view of every episode)
and ``OUT/<agent>/<episode>/recording.rrd`` (rerun; ``etsim view OUT/<agent>/<episode>`` makes it again).
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
from typing import TYPE_CHECKING, Any

from etsim.cli.arg_types import positive_float, positive_int, seed_int
from etsim.cli.defaults import AGENT_NAMES, DEFAULT_SCENE, IMAGE_RATE_HZ
from etsim.errors import EtsimError

if TYPE_CHECKING:
    from etsim.envs.evaluation import EpisodeLog, VOAgent
    from etsim.envs.event_vo import EventVOEnv


def add_parser(actions: argparse._SubParsersAction) -> None:
    """Register ``eval vo`` under the ``eval`` command's actions."""
    v = actions.add_parser(
        "vo", help="agents in the closed-loop EventVO env: drift table, trajectories, recordings"
    )
    _add_arguments(v)
    v.set_defaults(run=run_vo)


def parse_vo_args(argv: list[str]) -> argparse.Namespace:
    """``argv`` parsed as ``etsim eval vo``'s options, every default filled: how ``etsim demo`` calls it."""
    parser = argparse.ArgumentParser(prog="etsim eval vo")
    _add_arguments(parser)
    return parser.parse_args(argv)


def _add_arguments(v: argparse.ArgumentParser) -> None:
    """``eval vo``'s options."""
    v.add_argument(
        "--agents",
        default=",".join(AGENT_NAMES),
        help=f"comma-separated, of {', '.join(AGENT_NAMES)}; oracle:NOISE adds noise to its features: metres "
        "per coordinate (oracle:0.005), pixels per step (oracle:0.5px) or a pixel walk (oracle:1px@0.2s)",
    )
    v.add_argument("--scenes", default=DEFAULT_SCENE, help="comma-separated bundled names or scene files")
    v.add_argument(
        "--episodes",
        type=positive_int,
        default=1,
        help="episodes per scene and agent (seeds seed, seed+1, ...)",
    )
    v.add_argument("--seconds", type=positive_float, default=2.0, help="sim seconds per episode")
    v.add_argument("--out", type=Path, required=True)
    v.add_argument(
        "--checkpoint", type=Path, help="E-TraMamba model (default: the shipped checkpoints/small_*/model.pt)"
    )
    v.add_argument("--stereo", action="store_true", help="the stereo env (etsim/EventVOStereo-v0)")
    v.add_argument("--config", type=Path, help="env config YAML (default: configs/env/default.yaml)")
    v.add_argument("--width", type=int, help="image width (replaces the config's)")
    v.add_argument("--height", type=int, help="image height (replaces the config's)")
    v.add_argument("--seed", type=seed_int, default=0)
    v.add_argument(
        "--image-rate",
        type=positive_float,
        default=IMAGE_RATE_HZ,
        help="images per sim second in logs and recordings",
    )
    v.add_argument("--no-recording", action="store_true", help="skip the rerun recordings")
    v.add_argument(
        "--compare-to",
        action="append",
        default=[],
        metavar="AGENT",
        help="an agent of --agents (repeatable) every other agent is paired with, episode by episode: "
        "mean difference, 95%% bootstrap interval, lower/equal/higher (results.json 'paired', table.md)",
    )
    v.add_argument(
        "--threads",
        type=int,
        help="CPU threads for torch and numba per episode (default: theirs, one per core; 1 with --workers "
        "or --ray); episodes depend on it at float rounding (etsim.threads)",
    )
    v.add_argument(
        "--workers",
        type=positive_int,
        default=1,
        help="episodes in parallel processes (default 1); the same results as one process at --threads",
    )
    v.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help="run the episodes on the Ray cluster at ADDRESS ('local' starts one on this machine)",
    )


def _names(text: str, what: str) -> list[str]:
    """A comma-separated list, non-empty."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise EtsimError(f"--{what}: empty list")
    return names


def _make_agent(name: str, checkpoint: Path | None, env: EventVOEnv) -> VOAgent:
    """Agent ``name`` for ``env``: a module-level factory, so an episode's task pickles for workers."""
    from agents import make_agent

    return make_agent(name, env.config.max_features, checkpoint)


def _record(log: EpisodeLog, folder: Path) -> None:
    """Write the episode's rerun recording beside its other files."""
    from etsim.viz.recording import write_episode_recording

    write_episode_recording(log, folder / "recording.rrd")


def _panels(out: Path, results: dict[str, Any]) -> list[tuple[str, dict[str, tuple]]]:
    """Each episode's true and estimated paths per agent, read back from its TUM files, for the plot."""
    from etsim.vo.tum import read_tum

    panels: dict[str, dict[str, tuple]] = {}
    for name, summary in results["agents"].items():
        for row in summary["episodes"]:
            folder = out / name / row["episode"]
            panels.setdefault(row["episode"], {})[name] = (
                read_tum(folder / "gt.tum")[1],
                read_tum(folder / "est.tum")[1],
            )
    return list(panels.items())


def run_vo(args: argparse.Namespace) -> dict[str, Any]:
    """Evaluate, write the trajectory plot and recordings, print the table; return the results."""
    from agents import check_drives, default_checkpoint, parse_agent
    from etsim.data.scene_file import file_checksum
    from etsim.envs.config import load_env_config
    from etsim.envs.evaluation import evaluate_vo
    from etsim.threads import set_cpu_threads
    from etsim.train.checkpoint import load_checkpoint, model_config_of
    from etsim.viz.contact_sheet import write_png
    from etsim.viz.trajectory_plot import trajectory_plot

    agents, scenes = _names(args.agents, "agents"), _names(args.scenes, "scenes")
    for name in agents:
        try:
            parse_agent(name)
        except EtsimError as err:
            raise EtsimError(f"--agents: {err}") from None
    if len(set(agents)) < len(agents):
        raise EtsimError(f"--agents: an agent is named twice in {args.agents!r}")
    if args.threads is not None:
        try:
            set_cpu_threads(args.threads)
        except EtsimError as err:
            raise EtsimError(f"--threads: {err}") from None
    checkpoint = args.checkpoint
    if "etramamba" in agents and checkpoint is None:
        checkpoint = default_checkpoint(args.stereo)
    if "etramamba" in agents:  # the wrong kind fails now, not after the other agents have run
        mode = model_config_of(load_checkpoint(checkpoint), str(checkpoint)).mode
        try:
            check_drives(checkpoint, mode, args.stereo)
        except EtsimError as err:
            raise EtsimError(f"--checkpoint {err} ({'--stereo' if args.stereo else 'no --stereo'})") from None
    config = load_env_config(args.config).model_dump(mode="json")
    if config["action_mode"] != "features":
        raise EtsimError(
            f"--config {args.config}: action_mode {config['action_mode']!r}; the agents of eval vo send "
            "features (action_mode: features)"
        )
    config.update({k: v for k, v in (("width", args.width), ("height", args.height)) if v is not None})
    factories = {name: functools.partial(_make_agent, name, checkpoint) for name in agents}
    settings = {
        "checkpoint": file_checksum(checkpoint) if "etramamba" in agents else None,
        "recording": not args.no_recording,
    }
    results = evaluate_vo(
        factories,
        scenes,
        args.out,
        episodes=args.episodes,
        seconds=args.seconds,
        config=config,
        stereo=args.stereo,
        seed=args.seed,
        image_rate_hz=args.image_rate,
        on_episode=None if args.no_recording else _record,
        compare_to=args.compare_to,
        workers=args.workers,
        ray_address=args.ray,
        threads=args.threads,
        settings=settings,
    )
    write_png(args.out / "trajectories.png", trajectory_plot(_panels(args.out, results)))
    print((args.out / "table.md").read_text(), end="")
    print(f"wrote {args.out / 'results.json'}, table.md, trajectories.png and <agent>/<episode>/ folders")
    return results
