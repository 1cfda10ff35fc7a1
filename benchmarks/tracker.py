"""E-TraMamba's latency per tracking step, FLOPs and training throughput, Mamba against the Transformer.

Latency: one window forward (all ``iterations`` refinements) under ``torch.inference_mode``, warm-up runs
then the median of repeats, for N points and a window of w steps; ``--iterations 2 1`` times each model
at both refinement counts K in the same run (a checkpoint trained with ``iterations: 1`` runs the
second). The streaming tracker (``etsim.eval.learned``) runs the model once per stride s = w / 2 steps,
so the latency per tracking step is the window's time / s. Each model is built once per config and
backbone; the temporal encoding is off in every shipped config, so one model runs every window (a config
with it on is refused). The Transformer variant is the same config with ``backbone: transformer`` (same
tokens and heads), timed in the same run on the same inputs.

Inputs are synthetic but shaped like real ones: sparse event representations in [0, 1] (10 channels,
10% of values non-zero) at 346 x 260, smooth depth maps (mono+depth) or a right view and disparities
(stereo), points inside the image moving up to 3 px per step, initial estimates the truth plus 1 px.

FLOPs: ``torch.utils.flop_counter.FlopCounterMode`` over the forwards on the meta device (the counts do
not depend on values), for the paper's setting: 24 steps, 20 points, windows ``[k s, k s + w)`` that fit
(w = 12: [0, 12), [6, 18), [12, 24)). The counter counts matmuls and convolutions only (which includes
the scan's per-step h . C product, 2 L Di N per sequence); the rest of the selective scan's per-element
work is added analytically, 7 L Di N per sequence and scan direction, for ~9 L Di N in all
(notes/mamba.md §4). Norms, activations, softmaxes, grid_sample and other elementwise ops are not counted.

Training: windows/s of one optimiser step as ``etsim.train.trainer`` takes it (forward of every
iteration, the loss, backward, gradient clipping, AdamW; bfloat16 autocast on CUDA), batch 16, 16 points,
window 12, on synthetic windows; sequences/s = windows/s / windows per 24-step sequence as
``TrainWindows`` cuts them (the half window [0, 6) and [0, 12), [6, 18), [12, 24); all timed as full).

Usage: python benchmarks/tracker.py [--device cpu|cuda] [--quick] [--configs small_mono ...] [--threads N]
[--iterations K ...] [--json PATH]. ``--quick`` (a smoke run, < 1 min): small_mono, N = 20, w = 12, few
repeats, 1 thread. Prints a JSON record (with the machine, its load and the scan backend) and short
tables. Targets: a small config under 5 ms per step for 20 points (window 12) on the 2-core CPU; a paper
config at most 2.1 ms per step for 20 points on a GPU (the paper's 2.11 ms/frame).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from collections.abc import Callable

import torch
import torch.nn.functional as F
from machine import machine
from torch.utils.flop_counter import FlopCounterMode

from etsim.cli.arg_types import positive_int
from etsim.files import write_text_atomic
from etsim.models.config import PRESETS, ModelConfig, load_model_config
from etsim.models.etramamba import ETraMamba, WindowInputs, count_parameters
from etsim.models.loss import Targets
from etsim.models.mamba import param_groups
from etsim.models.selective_scan import scan_backend
from etsim.threads import set_cpu_threads
from etsim.train.config import TrainConfig
from etsim.train.trainer import optimizer_step, window_inputs

WIDTH, HEIGHT = 346, 260  # DAVIS346
FOCAL_PX = 260.0
BASELINE_M = 0.1
EVENT_DENSITY = 0.1  # share of non-zero values in the synthetic event representations
MAX_SPEED_PX = 3.0  # per tracking step
BACKBONES = ("mamba", "transformer")
POINTS = (20, 100, 400)
WINDOWS = (8, 12, 16, 32, 64)
#: The paper's configs on the CPU take seconds per window: this reduced grid there, the full one on CUDA.
CPU_PAPER_GRID = ((20,), (12,))
#: The paper's FLOPs setting (Table 4): a 24-step sequence, 20 points, stride = window / 2.
FLOP_STEPS, FLOP_POINTS = 24, 20
#: Table 4 of the paper, (backbone, window, groups) -> GFLOPs; quoted, not measured.
PAPER_GFLOPS = {
    ("transformer", 8, 2): 650,
    ("mamba", 8, 2): 655,
    ("mamba", 12, 2): 568,
    ("mamba", 16, 2): 496,
    ("mamba", 12, 3): 571,
}
#: The FLOP rows: the paper's ablation points and the Transformer at the windows it does not give.
FLOP_ROWS = (*PAPER_GFLOPS, ("transformer", 12, 2), ("transformer", 16, 2))
TRAIN_BATCH, TRAIN_POINTS, TRAIN_WINDOW = 16, 16, 12
SMALL_TARGET_MS, PAPER_TARGET_MS = 5.0, 2.1  # per tracking step, 20 points, window 12


def variant(name: str, backbone: str, **update: int | bool) -> ModelConfig:
    """Preset ``name`` with the given backbone (and other fields); refuses a temporal encoding."""
    cfg = load_model_config(name).model_copy(update={"backbone": backbone, **update})
    if cfg.temporal_encoding:
        raise SystemExit(f"{name}: temporal_encoding is on, so windows longer than {cfg.window} cannot run")
    return cfg


def synthetic_batch(
    cfg: ModelConfig, batch: int, steps: int, points: int, device: torch.device, gen: torch.Generator | None
) -> dict[str, torch.Tensor]:
    """A collated batch shaped like ``TrainWindows`` items (what ``window_inputs`` reads) on ``device``."""

    def rand(*shape: int) -> torch.Tensor:
        return torch.rand(*shape, generator=gen, device=device)

    def events() -> torch.Tensor:
        ev = rand(batch, steps, cfg.event_channels, HEIGHT, WIDTH)
        return ev.sub_(1 - EVENT_DENSITY).clamp_(min=0).div_(EVENT_DENSITY)

    size = torch.tensor([WIDTH - 1, HEIGHT - 1], device=device, dtype=torch.float32)
    start = 20 + rand(batch, 1, points, 2) * (size - 40)
    angle = rand(batch, 1, points) * 2 * math.pi
    speed = rand(batch, 1, points) * MAX_SPEED_PX
    velocity = torch.stack([angle.cos(), angle.sin()], dim=-1) * speed[..., None]
    t = torch.arange(steps, device=device, dtype=torch.float32).reshape(1, steps, 1, 1)
    xy = torch.minimum((start + t * velocity).clamp(min=0), size)
    noise = torch.randn(xy.shape, generator=gen, device=device)
    depth_m = 1 + 9 * rand(batch, 1, points).expand(batch, steps, points)
    K = torch.tensor([[FOCAL_PX, 0, WIDTH / 2], [0, FOCAL_PX, HEIGHT / 2], [0, 0, 1]], device=device)
    xyz = torch.stack(
        [(xy[..., 0] - K[0, 2]) / FOCAL_PX * depth_m, (xy[..., 1] - K[1, 2]) / FOCAL_PX * depth_m, depth_m],
        -1,
    )
    out = {
        "events": events(),
        "ref_gray": rand(batch, 1, HEIGHT, WIDTH),
        "queries": xy[:, 0].clone(),
        "intrinsics": K.expand(batch, 3, 3).clone(),
        "xy_init": (xy + noise).clamp(min=0).minimum(size),
        "trajs_2d": xy,
        "trajs_3d_cam": xyz,
        "visibs": rand(batch, steps, points) < 0.9,
    }
    if cfg.stereo:
        disparity = FOCAL_PX * BASELINE_M / depth_m
        out["events_right"] = events()
        out["baseline"] = torch.full((batch,), BASELINE_M, device=device)
        out["disparity"] = disparity
        out["disparity_init"] = (
            disparity + torch.randn(disparity.shape, generator=gen, device=device)
        ).clamp(min=0)
    else:
        coarse = 1 + 9 * rand(batch * steps, 1, 9, 12)
        metres = F.interpolate(coarse, size=(HEIGHT, WIDTH), mode="bilinear", align_corners=False)
        lo, hi = cfg.depth_range_m
        out["depth"] = ((metres.clamp(lo, hi) - lo) / (hi - lo)).reshape(batch, steps, 1, HEIGHT, WIDTH)
    return out


def sync(device: torch.device) -> None:
    """Wait for queued GPU work, so wall-clock time covers it."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def median_time(
    fn: Callable[[], object], device: torch.device, warmup: int, repeats: int, budget_s: float
) -> tuple[float, int]:
    """(median s, runs timed) of ``fn`` after ``warmup`` runs; stops past ``budget_s`` once 3 are timed."""
    for _ in range(warmup):
        fn()
    sync(device)
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < repeats and (len(times) < 3 or time.perf_counter() - start < budget_s):
        t0 = time.perf_counter()
        fn()
        sync(device)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), len(times)


def latency_grid(
    name: str, device: torch.device, args: argparse.Namespace
) -> tuple[tuple[int, ...], tuple[int, ...], str]:
    """(points, windows, note) to time for config ``name``: the full grid, or a reduced one and why."""
    if args.points or args.windows:
        return tuple(args.points or POINTS), tuple(args.windows or WINDOWS), "grid set on the command line"
    if args.quick:
        return (20,), (12,), "--quick: N = 20, window 12 only"
    if name.startswith("paper") and device.type == "cpu":
        return *CPU_PAPER_GRID, "paper config on the CPU: reduced grid N = 20, window 12 (full grid on cuda)"
    return POINTS, WINDOWS, "full grid"


def bench_latency(name: str, device: torch.device, args: argparse.Namespace) -> tuple[list[dict], str]:
    """Latency rows of config ``name``, both backbones on the same inputs, and the grid's note."""
    points, windows, note = latency_grid(name, device, args)
    models = {}
    for backbone in BACKBONES:
        torch.manual_seed(0)
        models[backbone] = ETraMamba(variant(name, backbone, resample=args.resample)).to(device).eval()
    rows = []
    gen = torch.Generator(device=device).manual_seed(0)
    for n in points:
        for w in windows:
            inp, _ = window_inputs(synthetic_batch(models["mamba"].cfg, 1, w, n, device, gen), device)
            for k in args.iterations or (models["mamba"].cfg.iterations,):
                rows.append({"config": name} | latency_row(models, inp, k, args, device))
            del inp
    return rows, note


def latency_row(
    models: dict[str, ETraMamba],
    inp: WindowInputs,
    iterations: int,
    args: argparse.Namespace,
    device: torch.device,
) -> dict:
    """One latency row: each backbone's window forward at ``iterations`` refinements on ``inp``."""
    n, w = inp.xy.shape[2], inp.xy.shape[1]
    row = {"resample": args.resample, "iterations": iterations, "points": n, "window": w, "stride": w // 2}
    for backbone, model in models.items():
        try:
            with torch.inference_mode():
                sec, runs = median_time(
                    lambda m=model, x=inp: m(x, iterations=iterations),
                    device,
                    args.warmup,
                    args.repeats,
                    args.budget_s,
                )
        except torch.OutOfMemoryError:
            row[f"{backbone}_ms_per_step"] = None
            row[f"{backbone}_note"] = "out of memory"
            torch.cuda.empty_cache()
            continue
        row[f"{backbone}_ms_per_window"] = round(sec * 1e3, 3)
        row[f"{backbone}_ms_per_step"] = round(sec * 1e3 / (w // 2), 3)
        row[f"{backbone}_runs"] = runs
    m, t = row.get("mamba_ms_per_step"), row.get("transformer_ms_per_step")
    row["transformer_over_mamba"] = round(t / m, 2) if m and t else None
    return row


def windows_in(steps: int, window: int) -> list[tuple[int, int]]:
    """The full sliding windows [k s, k s + w) of a ``steps``-step sequence, stride s = w / 2."""
    return [(lo, lo + window) for lo in range(0, steps - window + 1, window // 2)]


def count_flops(cfg: ModelConfig, steps: int, points: int) -> dict:
    """FLOPs of one window forward of ``steps`` steps and ``points`` points: counted, scan remainder, parts.

    Counted on the meta device with grad mode on, so the Transformer runs its plain (countable) attention
    path rather than the fused inference kernel.
    """
    meta = torch.device("meta")
    with meta:
        model = ETraMamba(cfg).eval()
        inp, _ = window_inputs(synthetic_batch(cfg, 1, steps, points, meta, None), meta)
        counter = FlopCounterMode(display=False)
        with counter:
            model(inp)
    counts = {key: sum(ops.values()) for key, ops in counter.get_flop_counts().items()}
    depth: dict[str, int] = {}  # each top-level part at its shallowest recorded depth (a ModuleList's items)
    for key in counts:
        if "." in key:
            top = key.split(".")[1]
            depth[top] = min(depth.get(top, key.count(".")), key.count("."))
    parts = {
        top: sum(v for key, v in counts.items() if key.count(".") == d and key.split(".")[1] == top)
        for top, d in depth.items()
    }
    parts["outside_modules"] = counter.get_total_flops() - sum(parts.values())
    scan = 0
    if cfg.backbone == "mamba":  # 4 directions, each L x sequences = steps x points, per group and iteration
        scan = 7 * cfg.iterations * cfg.groups * 4 * steps * points * cfg.expand * cfg.d_model * cfg.d_state
    return {"counted": counter.get_total_flops(), "scan_elementwise": scan, "parts": parts}


def bench_flops(names: list[str]) -> list[dict]:
    """GFLOPs of the paper's setting for each paper config in ``names``, at the paper's ablation points."""
    rows = []
    for name in names:
        for backbone, window, groups in FLOP_ROWS:
            cfg = variant(name, backbone, window=window, groups=groups)
            per_window = count_flops(cfg, window, FLOP_POINTS)
            first = count_flops(cfg, window // 2, FLOP_POINTS)
            n_windows = len(windows_in(FLOP_STEPS, window))
            total = n_windows * (per_window["counted"] + per_window["scan_elementwise"])
            rows.append(
                {
                    "config": name,
                    "backbone": backbone,
                    "window": window,
                    "groups": groups,
                    "windows": n_windows,
                    "counted_G": round(n_windows * per_window["counted"] / 1e9, 1),
                    "scan_elementwise_G": round(n_windows * per_window["scan_elementwise"] / 1e9, 2),
                    "total_G": round(total / 1e9, 1),
                    "paper_G": PAPER_GFLOPS.get((backbone, window, groups)),
                    "tracker_first_half_window_G": round(
                        (first["counted"] + first["scan_elementwise"]) / 1e9, 1
                    ),
                    "per_window_parts_G": {k: round(v / 1e9, 2) for k, v in per_window["parts"].items()},
                }
            )
    return rows


def bench_training(
    name: str, device: torch.device, args: argparse.Namespace, batch_size: int = TRAIN_BATCH
) -> list[dict]:
    """Windows/s and sequences/s of one optimiser step of config ``name`` on ``batch_size`` windows."""
    defaults = TrainConfig(dataset="(synthetic)")
    amp = device.type == "cuda"  # the trainer's amp: auto
    per_sequence = 1 + len(windows_in(FLOP_STEPS, TRAIN_WINDOW))
    rows = []
    for backbone in BACKBONES:
        torch.manual_seed(0)
        cfg = variant(name, backbone)
        model = ETraMamba(cfg).to(device).train()
        optimizer = torch.optim.AdamW(param_groups(model, defaults.weight_decay), lr=defaults.lr)
        gen = torch.Generator(device=device).manual_seed(0)
        batch = synthetic_batch(cfg, batch_size, TRAIN_WINDOW, TRAIN_POINTS, device, gen)
        inp, tgt = window_inputs(batch, device)

        def step(
            model: ETraMamba = model,
            inp: WindowInputs = inp,
            tgt: Targets = tgt,
            opt: torch.optim.Optimizer = optimizer,
        ) -> None:
            """One optimiser step: the trainer's own."""
            optimizer_step(model, inp, tgt, opt, defaults.grad_clip, amp)

        sec, runs = median_time(step, device, 1, args.train_steps, args.budget_s)
        rows.append(
            {
                "config": name,
                "backbone": backbone,
                "parameters": count_parameters(model),
                "batch": batch_size,
                "points": TRAIN_POINTS,
                "window": TRAIN_WINDOW,
                "amp_bf16": amp,
                "s_per_step": round(sec, 3),
                "steps_timed": runs,
                "windows_per_s": round(batch_size / sec, 2),
                "windows_per_24_step_sequence": per_sequence,
                "sequences_per_s": round(batch_size / sec / per_sequence, 3),
            }
        )
        del model, optimizer, batch, inp, tgt
    return rows


def judge(latency: list[dict], device: torch.device) -> list[dict]:
    """The targets at 20 points, window 12, Mamba backbone, per config and K: met, NOT met, or not judged."""
    out = []
    for name, k in sorted({(r["config"], r["iterations"]) for r in latency}):
        small = name.startswith("small")
        target = SMALL_TARGET_MS if small else PAPER_TARGET_MS
        where = "cpu" if small else "cuda"
        row = next(
            (
                r
                for r in latency
                if (r["config"], r["iterations"]) == (name, k) and r["points"] == 20 and r["window"] == 12
            ),
            None,
        )
        ms = row.get("mamba_ms_per_step") if row else None
        if device.type != where:
            verdict = "not judged: no GPU" if where == "cuda" else "not judged: the target is for the CPU"
        elif ms is None:
            verdict = "not judged: N = 20, window 12 not measured"
        else:
            verdict = "met" if ms <= target else "NOT met"
        out.append(
            {
                "config": name,
                "iterations": k,
                "target_ms_per_step": target,
                "on": where,
                "mamba_ms_per_step": ms,
                "verdict": verdict,
            }
        )
    return out


def print_tables(record: dict) -> None:
    """The short human-readable summary of ``record``."""
    print(
        f"\nlatency per tracking step = one window forward / stride (w / 2); device {record['device']}, "
        f"{record['machine']['torch_threads']} torch threads, scan backend {record['scan_backend']}, "
        f"patches re-read every iteration (resample): {any(r['resample'] for r in record['latency'])}"
    )
    for note in record["warnings"]:
        print(f"  WARNING: {note}")
    for name, note in record["latency_grids"].items():
        print(f"  {name}: {note}")
    print(
        f"{'config':<13} | K | {'N':>4} | {'w':>3} | {'mamba ms/step':>13} | "
        f"{'transformer ms/step':>19} | T/M"
    )
    for r in record["latency"]:
        print(
            f"{r['config']:<13} | {r['iterations']} | {r['points']:>4} | {r['window']:>3} | "
            f"{r['mamba_ms_per_step']!s:>13} | "
            f"{r['transformer_ms_per_step']!s:>19} | {r['transformer_over_mamba']}"
        )
    if record["flops"]:
        print(
            f"\nGFLOPs, {FLOP_STEPS} steps, {FLOP_POINTS} points, stride w/2 (matmul + conv counted, "
            "+ selective-scan elementwise 7 L Di N; other elementwise ops not counted)"
        )
        print(f"{'config':<13} | {'backbone':<11} | {'w':>3} | grps | wins | {'ours G':>7} | paper G")
        for r in record["flops"]:
            print(
                f"{r['config']:<13} | {r['backbone']:<11} | {r['window']:>3} | {r['groups']:>4} | "
                f"{r['windows']:>4} | {r['total_G']:>7} | {r['paper_G'] or '-':>7}"
            )
        print(
            "  (paper G: the paper's Table 4, mono or stereo not stated; the streaming tracker also runs "
            "the half window [0, w/2) first: tracker_first_half_window_G in the JSON)"
        )
    if record["training"] or record["training_skipped"]:
        print(
            f"\ntraining step (forward + backward + AdamW), batch {TRAIN_BATCH}, {TRAIN_POINTS} points, "
            f"window {TRAIN_WINDOW}"
        )
        print(
            f"{'config':<13} | {'backbone':<11} | {'s/step':>7} | {'windows/s':>9} | sequences/s (24 steps)"
        )
        for r in record["training"]:
            print(
                f"{r['config']:<13} | {r['backbone']:<11} | {r['s_per_step']:>7} | {r['windows_per_s']:>9} | "
                f"{r['sequences_per_s']}"
            )
        for note in record["training_skipped"]:
            print(f"  {note}")
    print()
    for t in record["targets"]:
        print(
            f"target {t['config']} (K = {t['iterations']}): <= {t['target_ms_per_step']} ms/step at N = 20, "
            f"w = 12 on {t['on']} "
            f"(mamba {t['mamba_ms_per_step']} ms): {t['verdict']}"
        )


def main() -> None:
    """Parse the options, run the three benchmarks, print the record and the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    parser.add_argument(
        "--quick", action="store_true", help="smoke run: small_mono, N = 20, w = 12, few repeats"
    )
    parser.add_argument("--configs", nargs="+", choices=PRESETS, help="default: all (--quick: small_mono)")
    parser.add_argument("--points", type=int, nargs="+", help="override the latency grid's N")
    parser.add_argument("--windows", type=int, nargs="+", help="override the latency grid's windows (even)")
    parser.add_argument("--warmup", type=int, help="latency warm-up runs (default 2, --quick 1)")
    parser.add_argument("--repeats", type=int, help="latency runs timed at most (default 10, --quick 3)")
    parser.add_argument("--train-steps", type=int, help="training steps timed at most (default 5, --quick 2)")
    parser.add_argument(
        "--budget-s", type=float, default=10.0, help="stop timing a case past this (>= 3 runs)"
    )
    parser.add_argument("--no-flops", action="store_true", help="skip the FLOP count")
    parser.add_argument("--no-training", action="store_true", help="skip the training throughput")
    parser.add_argument(
        "--threads",
        type=int,
        help="torch and numba CPU threads (default: their choice; --quick: 1, so a smoke run "
        "does not stall on a busy machine)",
    )
    parser.add_argument(
        "--resample",
        action="store_true",
        help="latency with the patches re-read at every iteration's estimates (resample: true, as the "
        "shipped small_mono checkpoint runs)",
    )
    parser.add_argument(
        "--iterations",
        type=positive_int,
        nargs="+",
        help="refinements K per window to time, each in the same run (default: each config's own)",
    )
    parser.add_argument("--json", help="also write the JSON record here (atomically)")
    args = parser.parse_args()
    if args.threads or args.quick:
        set_cpu_threads(args.threads or 1)
    args.warmup = args.warmup if args.warmup is not None else (1 if args.quick else 2)
    args.repeats = args.repeats or (3 if args.quick else 10)
    args.train_steps = args.train_steps or (2 if args.quick else 5)
    if any(w % 2 for w in args.windows or ()):
        parser.error("windows must be even (stride w/2)")
    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        parser.error("--device cuda: CUDA is not available")
    names = args.configs or (["small_mono"] if args.quick else list(PRESETS))
    load_before = os.getloadavg()[0]

    latency, grids = [], {}
    for name in names:
        rows, grids[name] = bench_latency(name, device, args)
        latency += rows
    paper_names = [n for n in names if n.startswith("paper")] or (["paper_mono"] if args.quick else [])
    flops = [] if args.no_flops else bench_flops(paper_names)
    training, skipped = [], []
    for name in [] if args.no_training else names:
        if name.startswith("paper") and device.type != "cuda":
            skipped.append(f"{name}: training throughput only on cuda")
            continue
        training += bench_training(name, device, args)
    info = machine()
    if device.type == "cuda":
        info["gpu"] = torch.cuda.get_device_name(device)
    info["load_average_1min_before"] = round(load_before, 2)
    info["load_average_1_5_15_after"] = [round(x, 2) for x in os.getloadavg()]
    warnings = []
    if device.type == "cpu" and torch.get_num_threads() > 1 and load_before > (os.cpu_count() or 1) - 1:
        warnings.append(
            f"load average {load_before:.1f} on {os.cpu_count()} cores with {torch.get_num_threads()} torch "
            "threads: OpenMP threads get descheduled and the Mamba scan's many small ops can stall (measured "
            "up to ~75x); compare with --threads 1"
        )
    record = {
        "benchmark": "tracker",
        "device": str(device),
        "scan_backend": scan_backend(  # what the latency runs take: inference, no gradient
            torch.zeros(1, 1, 1, device=device), torch.zeros(1, 1, device=device), needs_grad=False
        ),
        "warnings": warnings,
        "quick": args.quick,
        "machine": info,
        "image": [WIDTH, HEIGHT],
        "latency_definition": "median time of one window forward (inference_mode, all iterations) / stride, "
        "stride = window / 2 (the streaming tracker runs the model once per stride)",
        "latency_grids": grids,
        "latency": latency,
        "flops_setting": {"steps": FLOP_STEPS, "points": FLOP_POINTS, "stride": "window / 2"},
        "flops_not_counted": "norms, activations, softmax, grid_sample and other elementwise ops; the "
        "selective scan's elementwise work is added analytically (7 L Di N per sequence and direction, on "
        "top of the counted h . C matmul: ~9 L Di N in all)",
        "flops": flops,
        "training": training,
        "training_skipped": skipped,
        "targets": judge(latency, device),
    }
    text = json.dumps(record, indent=2)
    print(text)
    if args.json:
        write_text_atomic(args.json, text + "\n")
    print_tables(record)


if __name__ == "__main__":
    main()
