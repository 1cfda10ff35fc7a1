"""etsim's speed on a GPU in one JSON: EGL renders, the CUDA pixel model, the paper config, the whole loop.

Each figure comes from the benchmark that owns it, at the paper's sizes, with its target beside it:

- ``egl_render_fps``: RGB + depth ticks/s of the default scene at 346 x 260 through EGL
  (``benchmarks/render.py``'s ``bench``; ``gl_renderer`` names the GL device that drew them);
- ``pixel_model_Mev_s``: events/s of :class:`~etsim.events.pixel_model.EventSimulator` on the GPU, default
  preset, on ``benchmarks/events.py``'s frames (the CPU's figure on the same frames beside it);
- ``paper_ms_per_step_fp32`` and ``paper_ms_per_step_bf16``: the ``paper_mono`` model's latency per
  tracking step, 20 points, window 12, in float32 and under bfloat16 autocast
  (``benchmarks/tracker.py``'s ``latency_row``; the Transformer variant beside it); target at most 1 ms,
  the paper's 2.11 ms;
- ``paper_training_windows_per_s``: its training throughput (``bench_training``: bf16 autocast on CUDA);
- ``loop_sim_s_per_wall_s``: the whole closed loop, env + the E-TraMamba agent (the shipped
  ``small_mono`` checkpoint) with its model on the GPU (``benchmarks/env.py``'s ``bench_agent``), and
  ``loop_paper_sim_s_per_wall_s`` the same with random ``paper_mono`` weights, open loop (random weights
  lose the camera); target at least 5 sim s per wall s.

A part that fails leaves its figures ``null`` with the error and the others still run (the script then
exits 1): a GPU machine is lent for minutes. ``--tests-junit`` takes the JUnit XML of the CUDA tests'
pytest run (``benchmarks/gpu_check.sh`` passes it) into the record. ``--dry-run`` runs every part on the
CPU at a tiny size (64 x 48, few frames, a tiny model preset, a 0.1 s loop) in well under a minute, so CI
tests this script; its figures are not judged.

Usage: python benchmarks/gpu_check.py [--dry-run] [--json PATH] [--commit SHA] [--tests-junit XML]
[--budget-s S]. Prints the JSON record alone on stdout (progress goes to stderr); writes it atomically to
``--json`` (default ``results/gpu_check.json``, none for a dry run). ``--commit`` names the commit where
the copy has no ``.git``; no part starts past ``--budget-s`` seconds (its figures: not measured). Run on a
GPU machine through ``benchmarks/gpu_check.sh``, which installs the carried wheels, runs the CUDA tests
first and sets ``$ETSIM_GPU_CHECK_COMMAND``, the command the record names.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported

import argparse
import contextlib
import json
import shlex
import subprocess
import sys
import tempfile
import time
import traceback
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import env as env_bench
import events as events_bench
import numpy as np
import render as render_bench
import torch
import tracker as tracker_bench
import yaml
from machine import machine

from agents import default_checkpoint
from etsim.events.config import load_event_config
from etsim.events.pixel_model import EventSimulator
from etsim.files import write_text_atomic
from etsim.models.config import ModelConfig, load_model_config
from etsim.models.etramamba import ETraMamba
from etsim.models.selective_scan import scan_backend
from etsim.scene.library import DEFAULT_SCENE
from etsim.train.trainer import window_inputs

ROOT = Path(__file__).resolve().parents[1]
#: The command that ran the check, as ``benchmarks/gpu_check.sh`` sets it (else this script's own).
COMMAND_ENV = "ETSIM_GPU_CHECK_COMMAND"
DEFAULT_JSON = ROOT / "results" / "gpu_check.json"
PAPER_POINTS, PAPER_WINDOW = 20, 12
PAPER_MS_PER_FRAME = 2.11
#: The dry run's model: ``small_mono``'s structure (tokens, 2 groups, K = 2, window 12) at a few channels.
TINY_MODEL = {
    "d_model": 16,
    "d_state": 4,
    "attention_heads": 2,
    "cnn_channels": [8, 8, 16],
    "corr_hidden": 16,
    "pos_hidden": 16,
    "fusion_hidden": 32,
    "head_hidden": 16,
    "affine_hidden": 8,
}


@dataclass(frozen=True)
class Target:
    """A figure's target: at least or at most ``value``, and where it is set."""

    value: float
    at_least: bool
    source: str
    paper: float | None = None  # the paper's figure, where it gives one

    def verdict(self, measured: float) -> str:
        """``met`` or ``NOT met`` for ``measured``."""
        ok = measured >= self.value if self.at_least else measured <= self.value
        return "met" if ok else "NOT met"

    def as_dict(self) -> dict:
        """The JSON form: ``{"at_least": v}`` or ``{"at_most": v}`` and the source."""
        out = {"at_least" if self.at_least else "at_most": self.value, "source": self.source}
        return out if self.paper is None else out | {"paper": self.paper}


LATENCY_TARGET = Target(1.0, False, "issue 38; paper: the paper's ms per frame", PAPER_MS_PER_FRAME)
LOOP_TARGET = Target(5.0, True, "issue 38")
#: Each figure: (unit, target or None); the part that measures it is in :func:`parts`.
FIGURES: dict[str, tuple[str, Target | None]] = {
    "egl_render_fps": (
        "ticks/s",
        Target(100.0, True, "benchmarks/render.py: 346 x 260 on the 2-core CPU"),
    ),
    "pixel_model_Mev_s": (
        "M events/s",
        Target(5.0, True, "benchmarks/events.py: default preset, 346 x 260 on the 2-core CPU"),
    ),
    "paper_ms_per_step_fp32": ("ms per tracking step", LATENCY_TARGET),
    "paper_ms_per_step_bf16": ("ms per tracking step", LATENCY_TARGET),
    "paper_training_windows_per_s": ("windows/s", None),
    "loop_sim_s_per_wall_s": ("sim s per wall s", LOOP_TARGET),
    "loop_paper_sim_s_per_wall_s": ("sim s per wall s", LOOP_TARGET),
}


@dataclass(frozen=True)
class Size:
    """How big each part runs: the paper's sizes on the GPU, a tiny one for the dry run."""

    width: int
    height: int
    render_frames: int
    event_frames: int
    model: str  # a preset name or a model YAML
    warmup: int
    repeats: int
    train_steps: int
    train_batch: int
    budget_s: float
    loop_seconds: float
    loop_warmup: float


def real_size() -> Size:
    """The check's sizes on a GPU: 346 x 260, ``paper_mono``, a 2 s loop after a 1 s warm-up."""
    return Size(346, 260, 300, 300, "paper_mono", 5, 50, 5, tracker_bench.TRAIN_BATCH, 10.0, 2.0, 1.0)


def dry_size(folder: Path) -> Size:
    """The dry run's sizes: 64 x 48, a tiny model (written to ``folder``), a 0.1 s loop."""
    cfg = ModelConfig.model_validate(load_model_config("small_mono").model_dump() | TINY_MODEL)
    path = folder / "tiny_mono.yaml"
    path.write_text(yaml.safe_dump(cfg.model_dump(mode="json")))
    return Size(64, 48, 12, 8, str(path), 0, 1, 1, 2, 2.0, 0.1, 0.0)


def render_part(size: Size, device: torch.device) -> tuple[dict, dict]:
    """EGL ticks/s of the default scene, the mujoco.Renderer baseline beside it, and the GL renderer."""
    row = render_bench.bench(DEFAULT_SCENE, size.width, size.height, size.render_frames)
    return {"egl_render_fps": row["etsim_tick_fps"]}, {**row, "gl_renderer": gl_renderer()}


def gl_renderer() -> str:
    """GL_RENDERER of a MuJoCo GL context: the GPU, or a software rasteriser such as llvmpipe."""
    import mujoco
    from OpenGL import GL

    ctx = mujoco.GLContext(1, 1)
    ctx.make_current()
    try:
        return GL.glGetString(GL.GL_RENDERER).decode()
    finally:
        ctx.free()


def event_rate(sim: EventSimulator, grays: list[np.ndarray], times: np.ndarray) -> tuple[float, float, int]:
    """(frames/s, events/s, events) of ``sim`` over the frames after the first (which initialises)."""
    sim.step(grays[0], float(times[0]))
    n = 0
    t0 = time.perf_counter()
    for g, t in zip(grays[1:], times[1:], strict=True):
        n += len(sim.step(g, float(t)))  # the events come back as a NumPy array: the GPU has finished
    wall = time.perf_counter() - t0
    return (len(grays) - 1) / wall, n / wall, n


def events_part(size: Size, device: torch.device) -> tuple[dict, dict]:
    """Events/s of the pixel model on ``device`` and on the CPU, default preset, the same frames."""
    grays, times = events_bench.frames(size.width, size.height, size.event_frames)
    cfg = load_event_config("default")
    rows = {}
    for where in dict.fromkeys((device.type, "cpu")):
        sim = EventSimulator(size.height, size.width, cfg, seed=0, device=where)
        event_rate(sim, grays[:3], times[:3])  # compiles the CPU kernels, warms the GPU's
        fps, eps, count = event_rate(
            EventSimulator(size.height, size.width, cfg, seed=0, device=where), grays, times
        )
        rows[where] = {"fps": significant(fps), "Mev_s": significant(eps / 1e6), "events": count}
    details = {"width": size.width, "height": size.height, "preset": "default", "frames": len(grays) - 1}
    return {"pixel_model_Mev_s": rows[device.type]["Mev_s"]}, details | rows


def latency_part(size: Size, device: torch.device) -> tuple[dict, dict]:
    """Latency per step of the model at 20 points, window 12: float32, then bfloat16 autocast."""
    models = {}
    for backbone in tracker_bench.BACKBONES:
        torch.manual_seed(0)
        cfg = tracker_bench.variant(size.model, backbone, window=PAPER_WINDOW)
        models[backbone] = ETraMamba(cfg).to(device).eval()
    cfg = models["mamba"].cfg
    gen = torch.Generator(device=device).manual_seed(0)
    batch = tracker_bench.synthetic_batch(cfg, 1, PAPER_WINDOW, PAPER_POINTS, device, gen)
    inp, _ = window_inputs(batch, device)
    opts = argparse.Namespace(
        resample=cfg.resample, warmup=size.warmup, repeats=size.repeats, budget_s=size.budget_s
    )
    figures, rows = {}, {}
    for precision in ("fp32", "bf16"):
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16"):
            rows[precision] = tracker_bench.latency_row(models, inp, cfg.iterations, opts, device)
        figures[f"paper_ms_per_step_{precision}"] = rows[precision]["mamba_ms_per_step"]
    backend = scan_backend(
        torch.zeros(1, 1, 1, device=device), torch.zeros(1, 1, device=device), needs_grad=False
    )
    return figures, {"model": size.model, "scan_backend": backend, **rows}


def training_part(size: Size, device: torch.device) -> tuple[dict, dict]:
    """Windows/s of the trainer's optimiser step for the model (bf16 autocast on CUDA), both backbones."""
    opts = argparse.Namespace(train_steps=size.train_steps, budget_s=size.budget_s)
    rows = tracker_bench.bench_training(size.model, device, opts, size.train_batch)
    mamba = next(r for r in rows if r["backbone"] == "mamba")
    return {"paper_training_windows_per_s": mamba["windows_per_s"]}, {"model": size.model, "rows": rows}


def loop_part(size: Size, device: torch.device, folder: Path) -> tuple[dict, dict]:
    """Whole-loop sim s per wall s: the shipped agent in the closed loop, the model's random weights open."""
    opts = argparse.Namespace(
        stereo=False,
        scene=DEFAULT_SCENE,
        width=size.width,
        height=size.height,
        device=str(device),
        seconds=size.loop_seconds,
        warmup=size.loop_warmup,
        repeats=1,
        open_loop=False,
        passes=["fused"],  # the env's pixel model runs on the CPU
    )
    (shipped,) = env_bench.bench_agent("etramamba", opts, default_checkpoint(False))
    opts.open_loop = True
    (paper,) = env_bench.bench_agent("etramamba", opts, env_bench.random_checkpoint(size.model, folder))
    figures = {
        "loop_sim_s_per_wall_s": significant(shipped["sim_s"] / shipped["wall_s"]),
        "loop_paper_sim_s_per_wall_s": significant(paper["sim_s"] / paper["wall_s"]),
    }
    return figures, {
        "width": size.width,
        "height": size.height,
        "shipped_small_mono_closed_loop": shipped,
        "random_model_open_loop": paper | {"model": size.model},
    }


def parts(folder: Path) -> dict[str, tuple[Callable[[Size, torch.device], tuple[dict, dict]], tuple]]:
    """Each part's function and the figures it measures, in the order they run (untargeted training last)."""
    return {
        "render": (render_part, ("egl_render_fps",)),
        "events": (events_part, ("pixel_model_Mev_s",)),
        "latency": (latency_part, ("paper_ms_per_step_fp32", "paper_ms_per_step_bf16")),
        "loop": (
            lambda size, device: loop_part(size, device, folder),
            ("loop_sim_s_per_wall_s", "loop_paper_sim_s_per_wall_s"),
        ),
        "training": (training_part, ("paper_training_windows_per_s",)),
    }


def significant(x: float, digits: int = 4) -> float:
    """``x`` to ``digits`` significant digits (a small dry-run rate does not round to 0)."""
    return float(f"{x:.{digits}g}")


def figure(name: str, value: float | None, error: str | None, dry_run: bool) -> dict:
    """One figure's record: value, unit, target and verdict."""
    unit, target = FIGURES[name]
    if value is None:
        verdict = f"not measured: {error}" if error else "not measured"
    elif dry_run:
        verdict = "not judged: dry run"
    elif target is None:
        verdict = "not judged: no target set"
    else:
        verdict = target.verdict(value)
    return {
        "value": value,
        "unit": unit,
        "target": None if target is None else target.as_dict(),
        "verdict": verdict,
    }


def cuda_tests(junit: Path | None) -> dict | None:
    """Counts and failures of the CUDA tests' pytest run from its JUnit XML; None when not run."""
    if junit is None:
        return None
    root = ET.parse(junit).getroot()
    suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
    count = {k: sum(int(s.get(k, 0)) for s in suites) for k in ("tests", "failures", "errors", "skipped")}
    bad = [
        f"{case.get('classname')}.{case.get('name')}"
        for case in root.iter("testcase")
        if case.find("failure") is not None or case.find("error") is not None
    ]
    ran = [f"{case.get('classname')}.{case.get('name')}" for case in root.iter("testcase")]
    passed = count["tests"] - count["failures"] - count["errors"] - count["skipped"]
    return {"passed": passed, **count, "failed_tests": bad, "tests_run": ran}


def git_commit() -> str | None:
    """The checkout's HEAD commit (``+dirty`` with uncommitted changes), or None outside a git checkout."""
    try:
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+dirty" if dirty else "")


def versions(device: torch.device) -> dict:
    """Torch, CUDA, cuDNN and the GPU."""
    out = {
        "torch": torch.__version__,
        "cuda": torch.version.cuda,
        "cudnn": torch.backends.cudnn.version() if torch.backends.cudnn.is_available() else None,
    }
    if device.type == "cuda":
        props = torch.cuda.get_device_properties(device)
        out |= {
            "gpu": props.name,
            "gpu_memory_gib": round(props.total_memory / 2**30, 1),
            "compute_capability": f"{props.major}.{props.minor}",
        }
    return out


def check(dry_run: bool, commit: str | None, junit: Path | None, budget_s: float) -> dict:
    """Run every part (each alone in its errors; none started past ``budget_s``) and assemble the record."""
    device = torch.device("cpu" if dry_run else "cuda")
    started = time.perf_counter()
    values: dict[str, float | None] = {}
    errors: dict[str, str] = {}
    details: dict[str, dict] = {}
    seconds: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        size = dry_size(Path(tmp)) if dry_run else real_size()
        for name, (fn, names) in parts(Path(tmp)).items():
            if time.perf_counter() - started > budget_s:
                errors |= dict.fromkeys(names, f"skipped: the check ran past --budget-s {budget_s:g}")
                details[name] = {"error": errors[names[0]]}
                continue
            print(f"gpu_check: {name} ...", file=sys.stderr, flush=True)
            t0, cpu0 = time.perf_counter(), time.process_time()
            try:
                got, details[name] = fn(size, device)
                values |= got
            except Exception as error:  # one part's failure must not cost the other parts' figures
                traceback.print_exc(file=sys.stderr)
                for key in names:
                    errors[key] = f"{type(error).__name__}: {error}".splitlines()[0]
                details[name] = {"error": errors[names[0]]}
            seconds[name] = round(time.perf_counter() - t0, 1)
            cpu = time.process_time() - cpu0
            print(f"gpu_check: {name} took {seconds[name]} s ({cpu:.1f} s CPU)", file=sys.stderr, flush=True)
    figures = {k: figure(k, values.get(k), errors.get(k), dry_run) for k in FIGURES}
    info = machine() | versions(device)
    return {
        "benchmark": "gpu_check",
        "dry_run": dry_run,
        "device": str(device),
        "command": os.environ.get(COMMAND_ENV) or shlex.join(sys.orig_argv),
        "python_command": shlex.join(sys.orig_argv),
        "git_commit": commit or git_commit(),
        "machine": info,
        "size": {"width": size.width, "height": size.height, "model": Path(size.model).stem},
        "figures": figures,
        "cuda_tests": cuda_tests(junit),
        "details": details,
        "seconds": seconds | {"total": round(time.perf_counter() - started, 1)},
    }


def main() -> None:
    """Parse the options, run the check, print the record and write it."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--dry-run", action="store_true", help="every part on the CPU at a tiny size (a test of the script)"
    )
    parser.add_argument(
        "--json", type=Path, help=f"write the record here (default {DEFAULT_JSON.relative_to(ROOT)})"
    )
    parser.add_argument("--commit", help="the commit to record where the copy has no .git (else git's HEAD)")
    parser.add_argument("--tests-junit", type=Path, help="JUnit XML of the CUDA tests' pytest run")
    parser.add_argument(
        "--budget-s",
        type=float,
        default=360.0,
        help="start no part past this many seconds (default 360: the GPU check's 8 minutes, less the "
        "install and the CUDA tests)",
    )
    args = parser.parse_args()
    if not args.dry_run and not torch.cuda.is_available():
        parser.error("no CUDA device: run it on a GPU machine, or --dry-run on the CPU")
    if args.tests_junit is not None and not args.tests_junit.is_file():
        parser.error(f"--tests-junit {args.tests_junit}: no such file")
    with contextlib.redirect_stdout(sys.stderr):  # stdout carries the JSON record alone
        record = check(args.dry_run, args.commit, args.tests_junit, args.budget_s)
    text = json.dumps(record, indent=1)
    print(text)
    path = args.json or (None if args.dry_run else DEFAULT_JSON)
    if path is not None:
        write_text_atomic(path, text + "\n")
        print(f"gpu_check: wrote {path}", file=sys.stderr)
    failed = [k for k, f in record["figures"].items() if f["value"] is None]
    tests = record["cuda_tests"]
    if failed or (tests and (tests["failures"] or tests["errors"])):
        sys.exit(1)


if __name__ == "__main__":
    main()
