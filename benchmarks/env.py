"""Sim seconds per wall second of each agent in the closed-loop EventVO env (default 346 x 260, 240 Hz).

One episode per agent in the default scene (mono+depth, or ``--stereo``), timed in three parts: the whole
loop (env.step + agent.act), the agent alone (reset + act) and the env alone (the rest: rendering, the
pixel model, the SBT-Max tensors, the VO backend, the pilot). ``sim s / wall s`` is the episode's sim
time over each; the target is at least 0.5 for the small E-TraMamba agent at 346 x 260 (the agent's own
time: the env's renderer and pixel model are the same for every agent and benchmarked in
``benchmarks/render.py`` and ``benchmarks/events.py``; the whole-loop number is printed beside it).

As ``benchmarks/tracker.py`` does, each agent first plays an untimed warm-up episode (``--warmup``
sim seconds, by default the whole episode; the same seed, so the same steps): a process's first model
calls load the compiled kernels and oneDNN builds a primitive for each new input shape (an E-TraMamba
2 s episode took 3.31 s of agent time cold, 3.02-3.04 s when played again in the same process). Then
the episode runs ``--repeats`` times (the same work each time) and each part is the median;
``startup_s`` is that one-off cost: the warm-up's agent time over the median warm agent time of the
same steps.

The E-TraMamba agent runs the shipped ``checkpoints/small_mono/model.pt`` (``small_stereo`` with
``--stereo``), ``--checkpoint`` another, or ``--random-model PRESET`` random weights of a model preset
(same cost per window; re-detection can differ, as confidences do).

Usage: python benchmarks/env.py [--seconds S] [--agents a,b] [--width W --height H] [--stereo]
[--checkpoint CKPT | --random-model small_mono] [--device cpu|cuda] [--threads N] [--repeats N]
[--warmup S] [--open-loop] [--json PATH] [--quick]. ``--device cuda`` runs E-TraMamba's model on the GPU (the
env stays on the CPU).
``--open-loop`` replays the scene's path without the drift bound, so an agent that loses the camera in
the closed loop (its episode ends early, its first steps' warm-up windows dominate) is timed over the
whole episode too.
``--quick`` (a smoke run, seconds): 96 x 72, 0.1 s, one torch thread, random ``small_mono`` weights, one
repeat.
Prints a JSON record (with the machine and its load) and a short table.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import torch
from machine import machine

import etsim
from agents import AGENT_NAMES, default_checkpoint, make_agent
from etsim.files import write_text_atomic
from etsim.models.config import PRESETS, load_model_config
from etsim.models.etramamba import ETraMamba
from etsim.scene.library import DEFAULT_SCENE
from etsim.threads import set_cpu_threads
from etsim.train.checkpoint import save_checkpoint

TARGET_SIM_PER_WALL = 0.5


def random_checkpoint(preset: str, folder: Path) -> Path:
    """A model file of ``preset`` with random (seeded) weights."""
    cfg = load_model_config(preset)
    torch.manual_seed(0)
    path = folder / f"{preset}_random.pt"
    save_checkpoint(path, {"model": ETraMamba(cfg).state_dict(), "model_config": cfg.model_dump(mode="json")})
    return path


def play(name: str, args: argparse.Namespace, checkpoint: Path | None, seconds: float, prefix: int) -> dict:
    """One episode of agent ``name`` of ``seconds`` sim s, seed 0: its parts' wall times and counts.

    ``prefix_agent_s`` is the agent's time over the first ``prefix`` steps (reset included).
    """
    env_id = next(i for i, stereo in etsim.ENV_IDS.items() if stereo == args.stereo)
    config = {"width": args.width, "height": args.height, "episode_seconds": seconds}
    if args.open_loop:  # the scene's path, no drift bound: every agent timed over the whole episode
        config.update(pilot={"mode": "open_loop"}, termination={"max_drift_m": 1e9, "bounds_margin_m": 1e9})
    env = gym.make(env_id, scene=args.scene, config=config)
    agent = make_agent(name, env.unwrapped.config.max_features, checkpoint, args.device)
    start = time.perf_counter()
    obs, info = env.reset(seed=0)
    clock = time.perf_counter()
    agent.reset(obs, info, env.unwrapped.sensor)
    agent_s, steps, features, prefix_agent_s = time.perf_counter() - clock, 0, 0, None
    while True:
        clock = time.perf_counter()
        action = agent.act(obs, info)
        agent_s += time.perf_counter() - clock
        obs, _, terminated, truncated, info = env.step(action)
        steps, features = steps + 1, features + info["n_features"]
        if steps == prefix:
            prefix_agent_s = agent_s
        if terminated or truncated:
            break
    wall_s = time.perf_counter() - start
    env.close()
    return {
        "steps": steps,
        "sim_s": steps / env.unwrapped.config.tracking_rate_hz,
        "terminated": bool(terminated),
        "wall_s": wall_s,
        "agent_s": agent_s,
        "prefix_agent_s": prefix_agent_s,
        "features": features,
        "redetections": getattr(agent, "redetections", None),
    }


def bench_agent(name: str, args: argparse.Namespace, checkpoint: Path | None) -> dict:
    """Agent ``name``: an untimed warm-up episode, then ``args.repeats`` timed ones (medians)."""
    warm = play(name, args, checkpoint, args.warmup, prefix=0) if args.warmup > 0 else None
    prefix = warm["steps"] if warm else 0
    runs = [play(name, args, checkpoint, args.seconds, prefix) for _ in range(args.repeats)]
    last = runs[-1]
    wall_s = statistics.median(r["wall_s"] for r in runs)
    agent_s = statistics.median(r["agent_s"] for r in runs)
    env_s = statistics.median(r["wall_s"] - r["agent_s"] for r in runs)
    warm_prefix = [r["prefix_agent_s"] for r in runs if r["prefix_agent_s"] is not None]
    sim_s, steps = last["sim_s"], last["steps"]
    return {
        "agent": name,
        "steps": steps,
        "sim_s": sim_s,
        "terminated": last["terminated"],
        "repeats": len(runs),
        "wall_s": round(wall_s, 3),
        "agent_s": round(agent_s, 3),
        "env_s": round(env_s, 3),
        "agent_s_runs": [round(r["agent_s"], 3) for r in runs],
        "sim_s_per_wall_s": round(sim_s / wall_s, 4),
        "agent_sim_s_per_wall_s": round(sim_s / agent_s, 4) if agent_s > 0 else None,
        "agent_sim_s_per_wall_s_runs": [round(sim_s / r["agent_s"], 4) for r in runs if r["agent_s"] > 0],
        "env_sim_s_per_wall_s": round(sim_s / env_s, 4),
        "agent_ms_per_step": round(1000 * agent_s / steps, 3),
        "features_per_step": round(last["features"] / steps, 2),
        "redetections": last["redetections"],
        "warmup_sim_s": warm["sim_s"] if warm else 0.0,
        "startup_s": round(warm["agent_s"] - statistics.median(warm_prefix), 3) if warm_prefix else None,
    }


def main() -> None:
    """Parse the options, time every agent, print the record and the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", default=",".join(AGENT_NAMES))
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
        rows = [bench_agent(name, args, checkpoint) for name in agents]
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
        "target": {"agent": "etramamba", "agent_sim_s_per_wall_s_at_least": TARGET_SIM_PER_WALL},
    }
    print(json.dumps(record, indent=1))
    if args.json:
        write_text_atomic(args.json, json.dumps(record, indent=1))
    print(
        f"\n{args.width} x {args.height}, {'stereo' if args.stereo else 'mono+depth'}, {args.scene}, "
        f"{args.seconds:g} sim s each, {'open loop' if args.open_loop else 'closed loop'}; "
        f"{record['machine']['torch_threads']} torch threads, load "
        f"{load_before:.1f} -> {record['load_average_1min']['after']:.1f}"
    )
    print(
        f"sim s per wall s of the whole loop, of the agent alone (median of {args.repeats}, and each run) "
        f"and of the env alone, after a {args.warmup:g} sim s warm-up episode (start-up: its one-off cost)"
    )
    head = f"{'agent':<10} | {'all':>6} | {'agent':>7} | {'runs':<26} | {'env':>6} | ms/step | start-up s"
    print(f"{head} | features/step")
    for r in rows:
        each = ", ".join(f"{v:.3f}" for v in r["agent_sim_s_per_wall_s_runs"])
        print(
            f"{r['agent']:<10} | {r['sim_s_per_wall_s']:>6} | {r['agent_sim_s_per_wall_s']!s:>7} | "
            f"{each:<26} | {r['env_sim_s_per_wall_s']:>6} | {r['agent_ms_per_step']:>7} | "
            f"{r['startup_s']!s:>10} | {r['features_per_step']}"
        )
    for r in rows:
        if r["agent"] == "etramamba":
            verdict = "met" if (r["agent_sim_s_per_wall_s"] or 0) >= TARGET_SIM_PER_WALL else "NOT met"
            print(
                f"target: E-TraMamba agent >= {TARGET_SIM_PER_WALL} sim s per wall s (agent time) at "
                f"{args.width} x {args.height}: {r['agent_sim_s_per_wall_s']} (median of {r['repeats']}; "
                f"{verdict}; whole loop {r['sim_s_per_wall_s']})"
            )


if __name__ == "__main__":
    main()
