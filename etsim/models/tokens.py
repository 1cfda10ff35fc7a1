"""Track tokens (paper §3.2, supplement §A.2-A.5): patch CNN, affine-warped template, correlation, position.

Every encoder maps a (…, features) input to (…, d_model) so the tokens of T steps x N points can be summed
or concatenated as the paper's fusion equations say.
"""

from __future__ import annotations

import itertools

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_weights


class PatchCNN(nn.Module):
    """3x3 Conv-BN-ReLU stages then average pooling to a ``pool`` x ``pool`` grid: one vector per patch.

    The paper's stages keep the 31 x 31 resolution (stride 1) and pool globally (``pool`` 1, supp. §A.2);
    the CPU-sized variant strides by 2 per stage and keeps a 4 x 4 grid, whose flattened cells tell where
    in the patch the structure lies (a global pool forgets it). A linear projection follows whenever the
    pooled size differs from ``d_model``.
    """

    def __init__(
        self,
        in_channels: int,
        channels: tuple[int, ...],
        strides: tuple[int, ...],
        d_model: int,
        pool: int = 1,
    ):
        super().__init__()
        layers: list[nn.Module] = []
        c_in = in_channels
        for c_out, stride in zip(channels, strides, strict=True):
            layers += [
                nn.Conv2d(c_in, c_out, kernel_size=3, stride=stride, padding=1, bias=False),
                nn.BatchNorm2d(c_out),
                nn.ReLU(inplace=True),
            ]
            c_in = c_out
        self.net = nn.Sequential(*layers)
        self.pool = nn.AdaptiveAvgPool2d(pool)
        self._pooled = (pool, pool)
        pooled = c_in * pool * pool
        self.proj = nn.Identity() if pooled == d_model else nn.Linear(pooled, d_model)

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        """Features (..., d_model) of patches (..., C, P, P)."""
        lead = patches.shape[:-3]
        # channels-last: oneDNN runs these 3x3 convolutions of few channels faster in it (small_mono, 384
        # patches of 11 x 31 x 31, 2 threads: 13.3 -> 9.4 ms a call, the copy included; training 100 -> 60 ms)
        x = patches.reshape(-1, *patches.shape[-3:]).contiguous(memory_format=torch.channels_last)
        x = self._folded(x) if not (self.training or torch.is_grad_enabled()) else self.net(x)
        if tuple(x.shape[-2:]) != self._pooled:  # already the pooled size (the strided CNN): no op
            x = self.pool(x)
        return self.proj(x.flatten(1)).reshape(*lead, -1)

    def _folded(self, x: torch.Tensor) -> torch.Tensor:
        """``self.net(x)`` for inference, each BatchNorm folded into its convolution (torch's fusion).

        The same values to float rounding, one pass fewer per stage (0.34 of 3.2 ms per small_mono window);
        only without autograd, since the fused weights are new leaves that gradients would not pass.
        """
        layers = list(self.net)
        for conv, bn in zip(layers[0::3], layers[1::3], strict=True):
            w, b = fuse_conv_bn_weights(
                conv.weight, conv.bias, bn.running_mean, bn.running_var, bn.eps, bn.weight, bn.bias
            )
            x = F.relu(F.conv2d(x, w, b, conv.stride, conv.padding), inplace=True)
        return x


def mlp(sizes: tuple[int, ...], final_relu: bool) -> nn.Sequential:
    """Linear layers of the given sizes with ReLU between them (and after the last with ``final_relu``)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(itertools.pairwise(sizes)):
        layers.append(nn.Linear(a, b))
        if final_relu or i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class AffinePredictor(nn.Module):
    """A 2x2 warp of a point's reference template from its event features; identity at init.

    The last layer starts at zero, so the first steps of training see the plain template (supp. §A.2's
    "learned affine alignment"); the warp handles scale and rotation, the patch stays centred on the point.
    It reads the event features only, so the reference CNN runs once per point and window (what the
    paper's FLOP count implies).
    """

    def __init__(self, d_model: int, hidden: int):
        super().__init__()
        self.net = mlp((d_model, hidden, 4), final_relu=False)
        nn.init.zeros_(self.net[-1].weight)
        nn.init.zeros_(self.net[-1].bias)

    def forward(self, local: torch.Tensor) -> torch.Tensor:
        """Warp matrices (..., 2, 2) = I + a small learned residual."""
        delta = self.net(local).reshape(*local.shape[:-1], 2, 2)
        return torch.eye(2, dtype=delta.dtype, device=delta.device) + delta


def affine_patches(
    image: torch.Tensor, centers: torch.Tensor, warps: torch.Tensor, size: int
) -> torch.Tensor:
    """Patches (B, M, C, size, size) of ``image`` (B, C, H, W) sampled at ``center + warp @ offset``.

    ``centers`` (B, M, 2) pixel (x, y) with pixel centres at integers; ``warps`` (B, M, 2, 2). With identity
    warps this equals :func:`etsim.data.patches.extract_patches`. Zeros outside the image.
    """
    B, C, H, W = image.shape
    M = centers.shape[1]
    r = torch.arange(size, device=image.device, dtype=image.dtype) - size // 2
    oy, ox = torch.meshgrid(r, r, indexing="ij")
    offsets = torch.stack([ox, oy], dim=-1).reshape(1, 1, size * size, 2, 1)
    xy = centers[:, :, None, :] + (warps[:, :, None] @ offsets).squeeze(-1)  # (B, M, P*P, 2)
    grid = torch.stack([2 * xy[..., 0] / (W - 1) - 1, 2 * xy[..., 1] / (H - 1) - 1], dim=-1)
    out = F.grid_sample(
        image, grid.reshape(B, M * size, size, 2), mode="bilinear", padding_mode="zeros", align_corners=True
    )  # (B, C, M * size, size)
    return out.reshape(B, C, M, size, size).permute(0, 2, 1, 3, 4)


def shift_correlation(patches: torch.Tensor, radius: int, pool: int) -> torch.Tensor:
    """Normalised correlations (B, T, N, (2r+1)^2) of each step's event patch with the previous step's.

    The patches (B, T, N, C, P, P) are summed over channels (an event-density image, what KLT on event
    frames aligns), average-pooled by ``pool`` and made zero-mean; the previous step's centre
    ``(S - 2r)^2`` is slid over this step's at shifts of ``-r .. r`` cells (row-major, y then x) and
    divided by its own energy, so a structure that moved by ``(dx, dy)`` cells peaks near 1 at that
    shift. Step 0 is compared with itself.
    Computed without gradients: the patches are data read at detached estimates.
    """
    B, T, N = patches.shape[:3]
    with torch.no_grad():
        q = _density(patches, pool)
        S = q.shape[-1]
        k = S - 2 * radius
        if k < 1:
            raise ValueError(f"shift radius {radius} leaves no overlap in pooled patches of {S} cells")
        q = q.reshape(B, T, N, S, S)
        previous = torch.cat([q[:, :1], q[:, :-1]], dim=1)[..., radius : radius + k, radius : radius + k]
        out = _slide(q.reshape(B * T * N, 1, S, S), previous.reshape(B * T * N, 1, k, k))
        return out.reshape(B, T, N, -1)


def stereo_correlation(left: torch.Tensor, right: torch.Tensor, radius: int, pool: int) -> torch.Tensor:
    """Normalised correlations (B, T, N, 2r+1) of each left event patch with the right one along the row.

    As :func:`shift_correlation`, with the right patch (read at the current disparity) in place of the
    previous step's: the left patch's middle columns (all rows) slide over the right patch at horizontal
    shifts of ``-r .. r`` cells, so a disparity off by ``e`` px peaks near shift ``-e / pool``: the
    evidence a row-wise stereo matcher uses. Computed without gradients.
    """
    B, T, N = left.shape[:3]
    with torch.no_grad():
        q_left, q_right = _density(left, pool), _density(right, pool)
        S = q_left.shape[-1]
        k = S - 2 * radius
        if k < 1:
            raise ValueError(f"stereo radius {radius} leaves no overlap in pooled patches of {S} cells")
        return _slide(q_right, q_left[..., radius : radius + k]).reshape(B, T, N, -1)


def _density(patches: torch.Tensor, pool: int) -> torch.Tensor:
    """Event patches (B, T, N, C, P, P) as zero-mean channel sums pooled by ``pool``: (B T N, 1, S, S).

    Zero mean, so that a uniform level is no evidence of a shift. Patches already summed (C = 1) pass
    unchanged, so one sum can serve several correlations.
    """
    B, T, N = patches.shape[:3]
    P = patches.shape[-1]
    q = patches.sum(dim=3).reshape(B * T * N, 1, P, P)
    if pool > 1:  # avg_pool2d by 1 copies (1.3 ms for a small_mono window's patches)
        q = F.avg_pool2d(q, pool)
    return q - q.mean(dim=(-2, -1), keepdim=True)


def _slide(images: torch.Tensor, kernels: torch.Tensor) -> torch.Tensor:
    """Each image (M, 1, S, S) correlated with its own kernel (M, 1, h, w) over the kernel's energy.

    A depthwise convolution, one group per token; (M, shifts).
    """
    M, _, S, _ = images.shape
    out = F.conv2d(images.reshape(1, M, S, S), kernels, groups=M)
    energy = kernels.square().sum(dim=(1, 2, 3)).add_(1e-6)
    return out.reshape(M, -1) / energy[:, None]
