"""The paper's supervision (§3.4): L1 on 2D, disparity or depth and 3D, masked by visibility, gamma-weighted.

The confidence head needs a target the paper leaves open. Ours: a point counts as tracked at a step when
it is visible and its predicted 2D position of that iteration is within ``CONFIDENCE_RADIUS_PX`` of the
truth (DeepEvT's 3 px threshold); the target is that 0/1 flag (detached), fitted by binary cross-entropy
on every token, visible or not, so occluded points learn a low confidence.

Beside the paper's terms, an optional L1 on each step's 2D motion (``LossWeights.motion``, off by default;
``etsim train``'s ``motion_loss_weight``) scores how far each step's estimated motion is from the true one.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from etsim.models.etramamba import Prediction

#: A prediction within this 2D distance of a visible point's truth is "tracked" (the confidence target).
CONFIDENCE_RADIUS_PX = 3.0


@dataclass(frozen=True)
class LossWeights:
    """The balancing coefficients: the paper's lambdas are all 1; gamma 0.8 over iterations."""

    xy: float = 1.0
    z: float = 1.0  # disparity (stereo, px) or depth (mono+depth, m)
    xyz: float = 1.0
    confidence: float = 1.0
    gamma: float = 0.8
    #: L1 on each step's 2D motion (estimate's against the truth's, both steps visible); 0: the paper's
    #: loss. The position terms hardly see a step followed 20 % short (0.1 px of a 0.5 px step).
    motion: float = 0.0


#: The paper's weights (every lambda 1, gamma 0.8, no motion term): what training uses by default.
PAPER_LOSS = LossWeights()


@dataclass(frozen=True)
class Targets:
    """Ground truth for one window (B windows, T steps, N points).

    ``xy`` (B, T, N, 2) px, ``z`` (B, T, N) disparity px or depth m, ``xyz`` (B, T, N, 3) camera frame m,
    ``visible`` (B, T, N) bool.
    """

    xy: torch.Tensor
    z: torch.Tensor
    xyz: torch.Tensor
    visible: torch.Tensor


def track_loss(
    predictions: list[Prediction], targets: Targets, weights: LossWeights = PAPER_LOSS
) -> tuple[torch.Tensor, dict[str, float]]:
    """``sum_k gamma^(K-k) L_k`` over the K iterations, and the last iteration's terms (floats) for logs."""
    K = len(predictions)
    vis = targets.visible.to(predictions[0].xy.dtype)
    n_vis = vis.sum().clamp(min=1.0)
    total = predictions[0].xy.new_zeros(())
    terms: dict[str, float] = {}
    for k, pred in enumerate(predictions, start=1):
        err_xy = (pred.xy - targets.xy).abs().sum(-1)
        z = pred.disparity if pred.disparity is not None else pred.depth
        err_z = (z - targets.z).abs()
        err_xyz = (pred.xyz - targets.xyz).abs().sum(-1)
        l_xy = (err_xy * vis).sum() / n_vis
        l_z = (err_z * vis).sum() / n_vis
        l_xyz = (err_xyz * vis).sum() / n_vis
        tracked = targets.visible & ((pred.xy - targets.xy).norm(dim=-1) < CONFIDENCE_RADIUS_PX)
        l_conf = F.binary_cross_entropy_with_logits(pred.confidence, tracked.to(vis.dtype).detach())
        step = weights.xy * l_xy + weights.z * l_z + weights.xyz * l_xyz + weights.confidence * l_conf
        if weights.motion > 0:
            l_motion = _motion_loss(pred.xy, targets.xy, vis)
            step = step + weights.motion * l_motion
        total = total + weights.gamma ** (K - k) * step
        if k == K:
            terms = {
                "loss_xy": float(l_xy.detach()),
                "loss_z": float(l_z.detach()),
                "loss_xyz": float(l_xyz.detach()),
                "loss_conf": float(l_conf.detach()),
                "epe_px": float(((pred.xy - targets.xy).norm(dim=-1) * vis).sum().detach() / n_vis),
            }
            if weights.motion > 0:
                terms["loss_motion"] = float(l_motion.detach())
    terms["loss"] = float(total.detach())
    return total, terms


def _motion_loss(xy: torch.Tensor, xy_true: torch.Tensor, vis: torch.Tensor) -> torch.Tensor:
    """Mean L1 (x + y) between the estimated and true motion of each step, over steps visible at both ends."""
    both = vis[:, 1:] * vis[:, :-1]
    err = ((xy[:, 1:] - xy[:, :-1]) - (xy_true[:, 1:] - xy_true[:, :-1])).abs().sum(-1)
    return (err * both).sum() / both.sum().clamp(min=1.0)
