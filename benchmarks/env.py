"""Whole-loop sim seconds per wall second of each agent in the closed-loop EventVO env (346 x 260, 240 Hz).

The headline is the whole loop, what a user waits for: one episode per agent in the default scene
(mono+depth, or ``--stereo``), env.reset + agent.reset + every env.step and agent.act, over its sim
time. Beside it, each part's wall seconds (their calls timed in place): ``render`` (the scene's
renders and their readback, :meth:`etsim.render.stream.FrameStream.render_at`), ``pixel_model``
(:meth:`etsim.events.pixel_model.EventSimulator.step`), ``representations`` (the SBT-Max tensors of
each step), ``vo`` (the VO backend's update), ``agent`` (reset + act) and ``other`` (the rest: render
pacing from the motion field, the pilot, the oracle's features, depth readings, metrics), and the
renders per sim second. Targets on the 2-core CPU at 346 x 260: the oracle >= 1.0 and E-TraMamba >=
0.5 sim s per wall s of the whole loop.

``--passes fused,torch`` plays every agent with each implementation of the pixel model
(:mod:`etsim.events.pixel_model`; ``torch``: the full-frame torch passes, the CPU's path before the
fused pass), their episodes interleaved, so both see the same load on a shared machine.

As ``benchmarks/tracker.py`` does, each agent first plays an untimed warm-up episode (``--warmup``
sim seconds, by default the whole episode; the same seed, so the same steps): a process's first model
calls load the compiled kernels and oneDNN builds a primitive for each new input shape. Then the
episode runs ``--repeats`` times (the same work each time) and each figure is the median;
``startup_s`` is the one-off cost: the warm-up's agent time over the median warm agent time of the
same steps.

The E-TraMamba agent runs the shipped ``checkpoints/small_mono/model.pt`` (``small_stereo`` with
``--stereo``), ``--checkpoint`` another, or ``--random-model PRESET`` random weights of a model preset
(same cost per window; re-detection can differ, as confidences do).

Usage: python benchmarks/env.py [--seconds S] [--agents a,b] [--passes fused,torch] [--width W --height H]
[--stereo] [--checkpoint CKPT | --random-model small_mono] [--device cpu|cuda] [--threads N] [--repeats N]
[--warmup S] [--open-loop] [--json PATH] [--quick]. ``--device cuda`` runs E-TraMamba's model on the GPU
(the env stays on the CPU).
``--open-loop`` replays the scene's path without the drift bound, so an agent that loses the camera in
the closed loop (its episode ends early, its first steps' warm-up windows dominate) is timed over the
whole episode too.
``--quick`` (a smoke run, seconds): 96 x 72, 0.1 s, one torch thread, random ``small_mono`` weights, one
repeat.
Prints a JSON record (with the machine and its load) and a short table.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import gymnasium as gym
import torch
from machine import machine

import etsim
from agents import AGENT_NAMES, default_checkpoint, make_agent
from etsim.envs.event_vo import EventVOEnv
from etsim.events.pixel_model import PASSES, PASSES_ENV, EventSimulator
from etsim.files import write_text_atomic
from etsim.models.config import PRESETS, load_model_config
from etsim.models.etramamba import ETraMamba
from etsim.render.stream import FrameStream
from etsim.scene.library import DEFAULT_SCENE
from etsim.threads import set_cpu_threads
from etsim.train.checkpoint import save_checkpoint

#: Whole-loop sim s per wall s to reach on the 2-core CPU at 346 x 260, per agent.
TARGETS = {"oracle": 1.0, "etramamba": 0.5}
#: The env's parts whose calls are timed in place: (class, method).
TIMED = {
    "render": (FrameStream, "render_at"),
    "pixel_model": (EventSimulator, "step"),
    "representations": (EventVOEnv, "_event_tensors"),
    "vo": (EventVOEnv, "_estimate"),
}
PARTS = (*TIMED, "agent", "other")


def random_checkpoint(preset: str, folder: Path) -> Path:
    """A model file of ``preset`` with random (seeded) weights."""
    cfg = load_model_config(preset)
    torch.manual_seed(0)
    path = folder / f"{preset}_random.pt"
    save_checkpoint(path, {"model": ETraMamba(cfg).state_dict(), "model_config": cfg.model_dump(mode="json")})
    return path


@contextlib.contextmanager
def timed_parts() -> Iterator[dict[str, float]]:
    """Wall seconds spent in each of :data:`TIMED`'s methods while the block runs."""
    spent = dict.fromkeys(TIMED, 0.0)
    originals = {part: getattr(owner, name) for part, (owner, name) in TIMED.items()}

    def timer(part: str, method):
        def timed(*args, **kwargs):
            clock = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                spent[part] += time.perf_counter() - clock

        return timed

    for part, (owner, name) in TIMED.items():
        setattr(owner, name, timer(part, originals[part]))
    try:
        yield spent
    finally:
        for part, (owner, name) in TIMED.items():
            setattr(owner, name, originals[part])


@contextlib.contextmanager
def pixel_passes(passes: str) -> Iterator[None]:
    """The env's pixel models built with ``passes`` (through ``ETSIM_PIXEL_PASSES``) while the block runs."""
    before = os.environ.get(PASSES_ENV)
    os.environ[PASSES_ENV] = passes
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(PASSES_ENV)
        else:
            os.environ[PASSES_ENV] = before


def play(
    name: str, args: argparse.Namespace, checkpoint: Path | None, seconds: float, prefix: int, passes: str
) -> dict:
    """One episode of agent ``name`` of ``seconds`` sim s, seed 0: its parts' wall times and counts.

    ``prefix_agent_s`` is the agent's time over the first ``prefix`` steps (reset included).
    """
    env_id = next(i for i, stereo in etsim.ENV_IDS.items() if stereo == args.stereo)
    config = {"width": args.width, "height": args.height, "episode_seconds": seconds}
    if args.open_loop:  # the scene's path, no drift bound: every agent timed over the whole episode
        config.update(pilot={"mode": "open_loop"}, termination={"max_drift_m": 1e9, "bounds_margin_m": 1e9})
    env = gym.make(env_id, scene=args.scene, config=config)
    agent = make_agent(name, env.unwrapped.config.max_features, checkpoint, args.device)
    with pixel_passes(passes), timed_parts() as spent:
        start = time.perf_counter()
        obs, info = env.reset(seed=0)
        clock = time.perf_counter()
        agent.reset(obs, info, env.unwrapped.sensor)
        agent_s, steps, features, renders = time.perf_counter() - clock, 0, 0, info["renders"]
        prefix_agent_s = None
        while True:
            clock = time.perf_counter()
            action = agent.act(obs, info)
            agent_s += time.perf_counter() - clock
            obs, _, terminated, truncated, info = env.step(action)
            steps, features, renders = steps + 1, features + info["n_features"], renders + info["renders"]
            if steps == prefix:
                prefix_agent_s = agent_s
            if terminated or truncated:
                break
        wall_s = time.perf_counter() - start
    env.close()
    parts = {**spent, "agent": agent_s}
    parts["other"] = wall_s - sum(parts.values())
    return {
        "steps": steps,
        "sim_s": steps / env.unwrapped.config.tracking_rate_hz,
        "terminated": bool(terminated),
        "wall_s": wall_s,
        "parts_s": parts,
        "renders": renders,
        "prefix_agent_s": prefix_agent_s,
        "features": features,
        "redetections": getattr(agent, "redetections", None),
    }


def bench_agent(name: str, args: argparse.Namespace, checkpoint: Path | None) -> list[dict]:
    """Agent ``name`` with each of ``args.passes``: an untimed warm-up episode, then ``args.repeats``
    timed ones, the passes interleaved (medians)."""
    passes = args.passes
    warm = {p: play(name, args, checkpoint, args.warmup, 0, p) if args.warmup > 0 else None for p in passes}
    runs = {p: [] for p in passes}
    for _ in range(args.repeats):
        for p in passes:
            prefix = warm[p]["steps"] if warm[p] else 0
            runs[p].append(play(name, args, checkpoint, args.seconds, prefix, p))
    return [summary(name, p, runs[p], warm[p]) for p in passes]


def summary(name: str, passes: str, runs: list[dict], warm: dict | None) -> dict:
    """One row of the record: the medians of ``runs`` of agent ``name`` with pixel passes ``passes``."""
    last = runs[-1]
    sim_s, steps = last["sim_s"], last["steps"]
    wall_s = statistics.median(r["wall_s"] for r in runs)
    parts = {k: statistics.median(r["parts_s"][k] for r in runs) for k in PARTS}
    agent_s, env_s = parts["agent"], statistics.median(r["wall_s"] - r["parts_s"]["agent"] for r in runs)
    warm_prefix = [r["prefix_agent_s"] for r in runs if r["prefix_agent_s"] is not None]
    startup_s = warm["parts_s"]["agent"] - statistics.median(warm_prefix) if warm_prefix else None
    target = TARGETS.get(name)
    whole = sim_s / wall_s
    return {
        "agent": name,
        "pixel_passes": passes,
        "sim_s_per_wall_s": round(whole, 4),
        "target_sim_s_per_wall_s": target,
        "target_met": None if target is None else whole >= target,
        "sim_s_per_wall_s_runs": [round(sim_s / r["wall_s"], 4) for r in runs],
        "parts_s": {k: round(v, 3) for k, v in parts.items()},
        "parts_share": {k: round(v / wall_s, 3) for k, v in parts.items()},
        "renders_per_sim_s": round(last["renders"] / sim_s, 1),
        "ms_per_render": {k: round(1000 * parts[k] / last["renders"], 3) for k in ("render", "pixel_model")},
        "steps": steps,
        "sim_s": sim_s,
        "terminated": last["terminated"],
        "repeats": len(runs),
        "wall_s": round(wall_s, 3),
        "agent_s": round(agent_s, 3),
        "env_s": round(env_s, 3),
        "agent_sim_s_per_wall_s": round(sim_s / agent_s, 4) if agent_s > 0 else None,
        "env_sim_s_per_wall_s": round(sim_s / env_s, 4),
        "agent_ms_per_step": round(1000 * agent_s / steps, 3),
        "features_per_step": round(last["features"] / steps, 2),
        "redetections": last["redetections"],
        "warmup_sim_s": warm["sim_s"] if warm else 0.0,
        "startup_s": None if startup_s is None else round(startup_s, 3),
    }


def main() -> None:
    """Parse the options, time every agent, print the record and the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", default=",".join(AGENT_NAMES))
    parser.add_argument(
        "--passes", default="fused", help=f"comma-separated pixel-model passes, of {', '.join(PASSES)}"
    )
    parser.add_argument("--scene", default=DEFAULT_SCENE)
    parser.add_argument("--seconds", type=float, help="sim seconds per agent (default 2, --quick 0.1)")
    parser.add_argument("--width", type=int, help="default 346 (--quick 96)")
    parser.add_argument("--height", type=int, help="default 260 (--quick 72)")
    parser.add_argument("--stereo", action="store_true")
    parser.add_argument("--checkpoint", type=Path, help="E-TraMamba model (default: the shipped small one)")
    parser.add_argument("--random-model", choices=PRESETS, help="random weights of this model preset instead")
    parser.add_argument("--device", choices=("cpu", "cuda"), default="cpu", help="E-TraMamba's torch device")
    parser.add_argument("--threads", type=int, help="torch CPU threads (default: torch's; --quick: 1)")
    parser.add_argument("--repeats", type=int, help="timed episodes per agent (median; default 3)")
    parser.add_argument(
        "--warmup", type=float, help="sim s of the untimed warm-up episode (default: --seconds; 0: none)"
    )
    parser.add_argument("--json", help="also write the JSON record here (atomically)")
    parser.add_argument("--quick", action="store_true", help="smoke run: 96 x 72, 0.1 s, random small_mono")
    parser.add_argument(
        "--open-loop",
        action="store_true",
        help="replay the scene's path and never end on drift, so an agent that loses the camera is timed "
        "over the whole episode too (steady-state cost, not the closed loop's)",
    )
    args = parser.parse_args()
    args.seconds = args.seconds or (0.1 if args.quick else 2.0)
    args.repeats = args.repeats or (1 if args.quick else 3)
    args.warmup = args.seconds if args.warmup is None else args.warmup
    if args.device == "cuda" and not torch.cuda.is_available():
        parser.error("--device cuda: CUDA is not available")
    if args.repeats < 1 or not 0 <= args.warmup:
        parser.error(f"need --repeats >= 1 and --warmup >= 0, got {args.repeats} and {args.warmup}")
    args.passes = [p.strip() for p in args.passes.split(",") if p.strip()]
    if not args.passes or any(p not in PASSES for p in args.passes):
        parser.error(f"--passes: comma-separated names of {', '.join(PASSES)}, got {','.join(args.passes)!r}")
    args.width = args.width or (96 if args.quick else 346)
    args.height = args.height or (72 if args.quick else 260)
    if args.quick and not args.checkpoint:
        args.random_model = args.random_model or ("small_stereo" if args.stereo else "small_mono")
    if args.threads or args.quick:  # torch's and numba's: numba's layer resets torch's (etsim.threads)
        set_cpu_threads(args.threads or 1)
    agents = [a.strip() for a in args.agents.split(",") if a.strip()]
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        checkpoint = args.checkpoint
        if "etramamba" in agents and checkpoint is None:
            checkpoint = (
                random_checkpoint(args.random_model, Path(tmp))
                if args.random_model
                else default_checkpoint(args.stereo)
            )
        rows = [row for name in agents for row in bench_agent(name, args, checkpoint)]
    record = {
        "benchmark": "env",
        "scene": args.scene,
        "stereo": args.stereo,
        "width": args.width,
        "height": args.height,
        "seconds": args.seconds,
        "open_loop": args.open_loop,
        "repeats": args.repeats,
        "warmup_sim_s": args.warmup,
        "checkpoint": None
        if checkpoint is None
        else str(checkpoint if not args.random_model else args.random_model),
        "random_weights": bool(args.random_model) and args.checkpoint is None,
        "device": args.device,
        "machine": machine(),
        "load_average_1min": {"before": load_before, "after": os.getloadavg()[0]},
        "agents": rows,
        "targets_whole_loop_sim_s_per_wall_s": TARGETS,
    }
    print(json.dumps(record, indent=1))
    if args.json:
        write_text_atomic(args.json, json.dumps(record, indent=1))
    print_table(record, args)


def print_table(record: dict, args: argparse.Namespace) -> None:
    """The record's short table: the whole loop first, then the share of each part."""
    load = record["load_average_1min"]
    print(
        f"\n{args.width} x {args.height}, {'stereo' if args.stereo else 'mono+depth'}, {args.scene}, "
        f"{args.seconds:g} sim s each, {'open loop' if args.open_loop else 'closed loop'}; "
        f"{record['machine']['torch_threads']} torch threads, "
        f"load {load['before']:.1f} -> {load['after']:.1f} (1 min average)"
    )
    print(
        f"whole-loop sim s per wall s (median of {args.repeats}, after a {args.warmup:g} sim s warm-up), "
        "each part's share of the wall time, renders per sim s"
    )
    head = f"{'agent':<10} | {'passes':<6} | {'sim/wall':>8} | {'target':>9} | "
    head += " | ".join(f"{k:>8.8}" for k in PARTS)
    print(f"{head} | renders/s | agent-only sim/wall")
    for r in record["agents"]:
        target = "-" if r["target_sim_s_per_wall_s"] is None else f"{r['target_sim_s_per_wall_s']:g}"
        target += "" if r["target_met"] is None else (" met" if r["target_met"] else " NOT")
        shares = " | ".join(f"{100 * r['parts_share'][k]:>7.1f}%" for k in PARTS)
        print(
            f"{r['agent']:<10} | {r['pixel_passes']:<6} | {r['sim_s_per_wall_s']:>8} | {target:>9} | "
            f"{shares} | {r['renders_per_sim_s']:>9} | {r['agent_sim_s_per_wall_s']}"
        )


if __name__ == "__main__":
    main()
