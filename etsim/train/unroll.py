"""Unrolled training and validation: the streaming tracker's window schedule over whole sequences.

Single windows (:class:`~etsim.train.windows.TrainWindows`) start from the truth plus noise; at test time
a window starts from the previous window's own estimates, whose errors are neither small nor unbiased,
and a window's error is carried into every later one. Unrolling runs the tracker's schedule
(:func:`~etsim.train.windows.window_schedule`: the first windows, then sliding ones) on a batch of
sequences, each window initialised from the detached estimates of the windows before it exactly as
:class:`~etsim.eval.learned.LearnedTracker` does, so the model learns to correct the drift it makes
itself. Gradients stop between windows (as between iterations), so memory is one window's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from etsim.models.etramamba import Prediction, WindowInputs
from etsim.models.loss import CONFIDENCE_RADIUS_PX, PAPER_LOSS, LossWeights, Targets, track_loss
from etsim.train.windows import Window, extrapolation_operator, window_schedule


@dataclass
class Estimates:
    """The latest estimate of every step of a batch of sequences (B, T, N, ...), as the tracker keeps them."""

    xy: torch.Tensor  # (B, T, N, 2) px
    z: torch.Tensor  # (B, T, N) disparity px (stereo) or depth m
    xyz: torch.Tensor  # (B, T, N, 3) m, camera frame
    logit: torch.Tensor  # (B, T, N) confidence logits


def batch_to(batch: dict[str, torch.Tensor], device: torch.device) -> dict[str, torch.Tensor]:
    """A collated batch's tensors on ``device``."""
    return {k: v.to(device, non_blocking=True) for k, v in batch.items()}


def _extrapolate(values: torch.Tensor, win: Window, stride: int) -> None:
    """Fill ``values[:, known:hi]`` (time on dim 1) in place from ``[max(0, known - stride), known)``."""
    if win.known == 0:
        return  # nothing refined yet: every step keeps the queries' values
    lo = max(0, win.known - stride)
    k = win.known - lo
    if k == 1:
        values[:, win.known : win.hi] = values[:, lo : lo + 1]
        return
    E = values.new_tensor(extrapolation_operator(k, win.hi - lo))  # (new, k)
    values[:, win.known : win.hi] = torch.einsum("fk,bk...->bf...", E, values[:, lo : win.known])


def unroll(
    net: torch.nn.Module,
    batch: dict[str, torch.Tensor],
    window: int,
    on_window: Callable[[list[Prediction], Targets], None],
    *,
    warmup: bool = False,
    amp: bool = False,
    tail: bool = False,
) -> Estimates:
    """Refine a collated batch of :class:`~etsim.train.windows.TrainSequences` items window by window.

    ``on_window(predictions, targets)`` sees each window's iterations (to take a loss and backpropagate).
    ``window`` and ``warmup`` are the model config's (they fix the schedule). ``tail`` adds the offline
    tracker's last window ``[T - w, T)`` when the schedule ends before ``T``.
    Returns the final estimates.
    """
    b = batch
    stereo = "events_right" in b
    B, T, N, _ = b["trajs_2d"].shape
    stride = window // 2
    q = b["queries"]
    est = Estimates(
        xy=q[:, None].repeat(1, T, 1, 1),
        z=(b["disparity_init"][:, None].repeat(1, T, 1) if stereo else q.new_zeros(B, T, N)),
        xyz=q.new_zeros(B, T, N, 3),
        logit=q.new_zeros(B, T, N),
    )
    schedule = window_schedule(T, window, warmup)
    last = schedule[-1].hi if schedule else 0
    if tail and last < T:
        schedule.append(Window(max(0, T - window), last, T))
    device_type = q.device.type
    for win in schedule:
        sl = slice(win.lo, win.hi)
        _extrapolate(est.xy, win, stride)
        if stereo:
            _extrapolate(est.z, win, stride)
        if win.known:
            est.logit[:, win.known : win.hi] = est.logit[:, win.known - 1 : win.known]
        inp = WindowInputs(
            events=b["events"][:, sl],
            ref_gray=b["ref_gray"],
            queries=q,
            xy=est.xy[:, sl].clone(),
            intrinsics=b["intrinsics"],
            depth=None if stereo else b["depth"][:, sl],
            events_right=b["events_right"][:, sl] if stereo else None,
            disparity=est.z[:, sl].clone() if stereo else None,
            baseline=b.get("baseline"),
            confidence=est.logit[:, sl].clone(),
        )
        z_true = b["disparity"][:, sl] if stereo else b["trajs_3d_cam"][:, sl, :, 2]
        tgt = Targets(b["trajs_2d"][:, sl], z_true, b["trajs_3d_cam"][:, sl], b["visibs"][:, sl])
        with torch.autocast(device_type=device_type, dtype=torch.bfloat16, enabled=amp):
            preds = net(inp)
        on_window(preds, tgt)
        p = preds[-1]
        est.xy[:, sl] = p.xy.detach().float()
        if win.lo == 0:  # the queries are exact at their own step
            est.xy[:, 0] = q
        est.z[:, sl] = (p.disparity if stereo else p.depth).detach().float()
        est.xyz[:, sl] = p.xyz.detach().float()
        est.logit[:, sl] = p.confidence.detach().float()
    return est


def unrolled_step(
    net: torch.nn.Module,
    batch: dict[str, torch.Tensor],
    window: int,
    warmup: bool,
    optimizer: torch.optim.Optimizer,
    grad_clip: float,
    amp: bool,
    weights: LossWeights = PAPER_LOSS,
) -> dict[str, float]:
    """One optimiser step on a batch of sequences: every window's loss (mean over windows), one update.

    Each window backpropagates as soon as it is done, so only one window's graph is alive.
    """
    optimizer.zero_grad(set_to_none=True)
    n = len(window_schedule(batch["trajs_2d"].shape[1], window, warmup))
    sums: dict[str, float] = {}

    def on_window(preds: list[Prediction], tgt: Targets) -> None:
        loss, terms = track_loss(preds, tgt, weights)
        (loss / n).backward()
        for key, v in terms.items():
            sums[key] = sums.get(key, 0.0) + v / n

    unroll(net, batch, window, on_window, warmup=warmup, amp=amp)
    torch.nn.utils.clip_grad_norm_(net.parameters(), grad_clip)
    optimizer.step()
    return sums


@torch.no_grad()
def validate_sequences(
    model: torch.nn.Module, loader, window: int, warmup: bool, device: torch.device
) -> dict[str, float]:
    """Tracking errors of the unrolled tracker (tail included) on validation sequences, over visible steps.

    ``val_epe_px`` mean 2D error; ``val_within_3px`` fraction within the confidence radius;
    ``val_z_err`` mean |disparity| px or |depth| m error; ``val_xyz_err_m`` mean 3D distance; ``val_loss``
    the mean loss of the windows.
    """
    model.eval()
    sums = {"epe": 0.0, "within": 0.0, "z": 0.0, "xyz": 0.0, "n": 0.0, "loss": 0.0, "windows": 0}

    def on_window(preds: list[Prediction], tgt: Targets) -> None:
        sums["loss"] += float(track_loss(preds, tgt)[0])
        sums["windows"] += 1

    for batch in loader:
        b = batch_to(batch, device)
        est = unroll(model, b, window, on_window, warmup=warmup, tail=True)
        vis = b["visibs"].bool()
        err = (est.xy - b["trajs_2d"]).norm(dim=-1)[vis]
        z_true = b["disparity"] if "disparity" in b else b["trajs_3d_cam"][..., 2]
        sums["epe"] += float(err.sum())
        sums["within"] += float((err < CONFIDENCE_RADIUS_PX).sum())
        sums["z"] += float((est.z - z_true).abs()[vis].sum())
        sums["xyz"] += float((est.xyz - b["trajs_3d_cam"]).norm(dim=-1)[vis].sum())
        sums["n"] += float(vis.sum())
    model.train()
    n = max(sums["n"], 1.0)
    return {
        "val_loss": sums["loss"] / max(sums["windows"], 1),
        "val_epe_px": sums["epe"] / n,
        "val_within_3px": sums["within"] / n,
        "val_z_err": sums["z"] / n,
        "val_xyz_err_m": sums["xyz"] / n,
    }
