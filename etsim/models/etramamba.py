"""E-TraMamba (paper §3.2-3.3, supplement §A): track tokens, directional-Mamba refinement, heads, K rounds.

The model works on one window of T tracking steps and N points: it takes current estimates of every
point's position (and depth or disparity) at every step, and refines them ``iterations`` times. Positions
are re-sampled between iterations from the refined estimates, which are detached there, so each
iteration's gradient only flows through its own tokens. The streaming tracker (``etsim.eval.learned``)
slides this window over a sequence.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from etsim.data.patches import extract_patches
from etsim.errors import EtsimError
from etsim.models.config import ModelConfig
from etsim.models.heads import BinHead, ScalarHead
from etsim.models.refinement import build_backbone
from etsim.models.tokens import (
    AffinePredictor,
    PatchCNN,
    affine_patches,
    mlp,
    shift_correlation,
    stereo_correlation,
)

#: Smallest disparity turned into depth, px: keeps Z = fx b / d finite for points at infinity.
MIN_DISPARITY_PX = 0.5


@dataclass
class WindowInputs:
    """One window: T steps of sensor data for B samples, N points each, and the current estimates.

    ``events`` (B, T, C, H, W) and for stereo ``events_right``; for mono+depth ``depth`` (B, T, 1, H, W)
    normalised as ``etsim.data.torch_dataset.normalize_depth``. ``ref_gray`` (B, 1, H, W) is the frame the
    queries ``queries`` (B, N, 2) px were picked in; ``xy`` (B, T, N, 2) px the initial positions;
    ``disparity`` (B, T, N) px the initial disparities (stereo; mono+depth starts from the depth map at
    ``xy``); ``confidence`` (B, T, N) initial logits (None: 0).
    """

    events: torch.Tensor
    ref_gray: torch.Tensor
    queries: torch.Tensor
    xy: torch.Tensor
    intrinsics: torch.Tensor  # (B, 3, 3)
    depth: torch.Tensor | None = None
    events_right: torch.Tensor | None = None
    disparity: torch.Tensor | None = None
    baseline: torch.Tensor | None = None  # (B,) m
    confidence: torch.Tensor | None = None


@dataclass
class Prediction:
    """One iteration's estimates for every step and point of the window."""

    xy: torch.Tensor  # (B, T, N, 2) px
    depth: torch.Tensor  # (B, T, N) m, planar z
    xyz: torch.Tensor  # (B, T, N, 3) m, camera frame
    confidence: torch.Tensor  # (B, T, N) logits
    disparity: torch.Tensor | None = None  # (B, T, N) px (stereo)


class ETraMamba(nn.Module):
    """The tracker network, mono+depth or stereo, with the Mamba or the Transformer backbone."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        d = cfg.d_model
        self.patch_cnn = PatchCNN(cfg.input_channels, cfg.cnn_channels, cfg.cnn_strides, d, cfg.cnn_pool)
        self.ref_cnn = PatchCNN(1, cfg.cnn_channels, cfg.cnn_strides, d, cfg.cnn_pool)
        self.affine = AffinePredictor(d, cfg.affine_hidden)
        corr_in = (3 if cfg.stereo else 4) + sum((2 * r + 1) ** 2 for r, _ in cfg.shift_scales)
        corr_in += sum(2 * r + 1 for r, _ in cfg.stereo_shifts)
        self.corr_mlp = mlp((corr_in, cfg.corr_hidden, d), final_relu=True)
        self.pos_mlp = mlp((2, cfg.pos_hidden, d), final_relu=False)
        if cfg.stereo and cfg.stereo_fusion == "sum":
            self.fusion = mlp((2 * d, d, d), final_relu=False)
        elif cfg.stereo:  # [local, corr, ref, right local + right position]
            self.fusion = mlp((4 * d, cfg.fusion_hidden, d), final_relu=False)
        else:
            self.fusion = mlp((3 * d, cfg.fusion_hidden, d), final_relu=False)
        self.time_embedding = nn.Parameter(torch.zeros(cfg.window, d)) if cfg.temporal_encoding else None
        self.backbone = build_backbone(cfg)
        r = cfg.xy_range_px
        self.x_head = BinHead(d, cfg.head_hidden, cfg.xy_bins, -r, r)
        self.y_head = BinHead(d, cfg.head_hidden, cfg.xy_bins, -r, r)
        if cfg.stereo:
            self.disparity_head = BinHead(d, cfg.head_hidden, cfg.disparity_bins, 0.0, cfg.disparity_max_px)
        else:
            self.depth_head = ScalarHead(d, cfg.head_hidden)
        self.confidence_head = ScalarHead(d, cfg.head_hidden)

    def forward(self, inp: WindowInputs, iterations: int | None = None) -> list[Prediction]:
        """The estimates after each of ``iterations`` (default ``cfg.iterations``) refinements."""
        cfg = self.cfg
        self._check(inp)
        B, T, N, _ = inp.xy.shape
        H, W = inp.events.shape[-2:]
        images = inp.events.flatten(0, 1)  # (B T, C, H, W)
        depth_maps = None if cfg.stereo else inp.depth.flatten(0, 1)
        right = inp.events_right.flatten(0, 1) if cfg.stereo else None
        fx = inp.intrinsics[:, 0, 0].reshape(B, 1, 1)
        xy = inp.xy
        conf = inp.confidence if inp.confidence is not None else xy.new_zeros(B, T, N)
        if cfg.stereo:
            disparity = inp.disparity
            depth = fx * inp.baseline.reshape(B, 1, 1) / disparity.clamp(min=MIN_DISPARITY_PX)
        else:
            disparity = None
            depth = self._depth_at(depth_maps, xy)
        ref = None
        scale = xy.new_tensor([W, H])
        out = []
        for k in range(iterations or cfg.iterations):
            xy, depth, conf = xy.detach(), depth.detach(), conf.detach()
            disparity = disparity.detach() if disparity is not None else None
            if k == 0 or cfg.resample:
                local, rho, local_right = self._appearance(images, depth_maps, right, xy, disparity)
                if ref is None:
                    ref = self._reference(inp, local)
            corr = self.corr_mlp(self._correlation(rho, xy, depth))
            pos = self.pos_mlp(xy / scale) if cfg.position_encoding else 0.0
            if cfg.stereo:
                xy_right = xy - torch.stack([disparity, torch.zeros_like(disparity)], dim=-1)
                pos_right = self.pos_mlp(xy_right / scale) if cfg.position_encoding else 0.0
            if cfg.stereo and cfg.stereo_fusion == "sum":
                left_tok = local + corr + ref + pos
                right_tok = local_right + corr + ref + pos_right
                tokens = self.fusion(torch.cat([left_tok, right_tok], dim=-1))
            elif cfg.stereo:
                right_tok = local_right + pos_right
                tokens = self.fusion(torch.cat([local, corr, ref.expand_as(local), right_tok], dim=-1)) + pos
            else:
                tokens = self.fusion(torch.cat([local, corr, ref.expand_as(local)], dim=-1)) + pos
            if self.time_embedding is not None:
                tokens = tokens + self.time_embedding[:T, None]
            for group in self.backbone:
                tokens = group(tokens)
            xy = xy + torch.stack([self.x_head(tokens), self.y_head(tokens)], dim=-1)
            if cfg.stereo:
                disparity = self.disparity_head(tokens, prior=disparity, prior_sigma=cfg.disparity_prior_px)
                depth = fx * inp.baseline.reshape(B, 1, 1) / disparity.clamp(min=MIN_DISPARITY_PX)
            else:
                depth = (depth + self.depth_head(tokens)).clamp(*cfg.depth_range_m)
            conf = conf + self.confidence_head(tokens)
            out.append(Prediction(xy, depth, backproject(xy, depth, inp.intrinsics), conf, disparity))
        return out

    def _appearance(
        self,
        images: torch.Tensor,
        depth_maps: torch.Tensor | None,
        right: torch.Tensor | None,
        xy: torch.Tensor,
        disparity: torch.Tensor | None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """Patch features (B, T, N, d) at ``xy``, the correlations (B, T, N, 1 [+ shifts]), right features.

        rho is the mean over the patch of P_t * P_{t-1} of the left event patches (values in [0, 1]); the
        first step of the window is compared with itself. The shift correlations
        (:func:`~etsim.models.tokens.shift_correlation`) of ``shift_radius`` and ``extra_shifts`` follow it,
        then for stereo the left/right ones of ``stereo_shifts``
        (:func:`~etsim.models.tokens.stereo_correlation`).
        """
        B, T = xy.shape[:2]
        size = self.cfg.patch_size
        sources = [images] if depth_maps is None else [images, depth_maps]  # the CNN's input channels
        patches = extract_patches(sources, xy.flatten(0, 1), size).unflatten(0, (B, T))
        events = patches[:, :, :, : images.shape[1]]
        dims = (-3, -2, -1)
        first = events[:, :1].square().mean(dim=dims)  # step 0 against itself
        rho = torch.cat([first, (events[:, 1:] * events[:, :-1]).mean(dim=dims)], dim=1)[..., None]
        density = events.sum(dim=3, keepdim=True)  # summed once for every correlation below
        shifts = [shift_correlation(density, radius, pool) for radius, pool in self.cfg.shift_scales]
        rho = torch.cat([rho, *shifts], dim=-1)
        local = self.patch_cnn(patches)
        local_right = None
        if right is not None:
            xy_right = xy - torch.stack([disparity, torch.zeros_like(disparity)], dim=-1)
            right_patches = extract_patches(right, xy_right.flatten(0, 1), size).unflatten(0, (B, T))
            local_right = self.patch_cnn(right_patches)
            stereo = [
                stereo_correlation(density, right_patches, r, pool) for r, pool in self.cfg.stereo_shifts
            ]
            rho = torch.cat([rho, *stereo], dim=-1)
        return local, rho, local_right

    def _reference(self, inp: WindowInputs, local: torch.Tensor) -> torch.Tensor:
        """Template features (B, 1, N, d): the ``ref_gray`` square at each query, affinely warped.

        The warp comes from the window's mean event features (:class:`AffinePredictor`).
        """
        warps = self.affine(local.mean(dim=1))  # (B, N, 2, 2)
        patches = affine_patches(inp.ref_gray, inp.queries, warps, self.cfg.patch_size)
        return self.ref_cnn(patches)[:, None]

    def _depth_at(self, depth_maps: torch.Tensor, xy: torch.Tensor) -> torch.Tensor:
        """Metric depth (B, T, N) read bilinearly from the normalised depth maps (B T, 1, H, W) at ``xy``."""
        B, T, N, _ = xy.shape
        lo, hi = self.cfg.depth_range_m
        norm = extract_patches(depth_maps, xy.flatten(0, 1), size=1).reshape(B, T, N)
        return (lo + norm * (hi - lo)).clamp(lo, hi)

    def _correlation(self, rho: torch.Tensor, xy: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """(dx, dy[, dd], rho[, shifts]) per token: the estimates' motion since the previous step, and rho.

        dx, dy are divided by the x/y heads' range so they are O(1); the window's first step has zero motion.
        """
        dxy = (xy - torch.cat([xy[:, :1], xy[:, :-1]], dim=1)) / self.cfg.xy_range_px
        parts = [dxy]
        if not self.cfg.stereo:
            parts.append((depth - torch.cat([depth[:, :1], depth[:, :-1]], dim=1))[..., None])
        parts.append(rho)
        return torch.cat(parts, dim=-1)

    def _check(self, inp: WindowInputs) -> None:
        """Raise unless ``inp`` carries what this model's mode needs, in matching shapes."""
        cfg = self.cfg
        if inp.xy.ndim != 4 or inp.xy.shape[-1] != 2:
            raise EtsimError(f"xy must be (B, T, N, 2), got {tuple(inp.xy.shape)}")
        B, T, N, _ = inp.xy.shape
        if inp.events.shape[:3] != (B, T, cfg.event_channels):
            raise EtsimError(
                f"events must be (B, T, {cfg.event_channels}, H, W) with B={B}, T={T}, "
                f"got {tuple(inp.events.shape)}"
            )
        if inp.queries.shape != (B, N, 2):
            raise EtsimError(f"queries must be (B, N, 2) = ({B}, {N}, 2), got {tuple(inp.queries.shape)}")
        if cfg.temporal_encoding and T > cfg.window:
            raise EtsimError(f"a window of {T} steps is longer than the temporal encoding's {cfg.window}")
        needs = ("events_right", "disparity", "baseline") if cfg.stereo else ("depth",)
        missing = [name for name in needs if getattr(inp, name) is None]
        if missing:
            raise EtsimError(f"the {cfg.mode} model needs {', '.join(missing)}")


def backproject(xy: torch.Tensor, depth: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """Camera-frame points (B, T, N, 3) of pixels xy (B, T, N, 2) at planar depth, intrinsics K (B, 3, 3)."""
    fx, fy = K[:, 0, 0].reshape(-1, 1, 1), K[:, 1, 1].reshape(-1, 1, 1)
    cx, cy = K[:, 0, 2].reshape(-1, 1, 1), K[:, 1, 2].reshape(-1, 1, 1)
    x = (xy[..., 0] - cx) / fx * depth
    y = (xy[..., 1] - cy) / fy * depth
    return torch.stack([x, y, depth], dim=-1)


def count_parameters(module: nn.Module) -> int:
    """The number of trainable parameters."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)
