"""Square patches around points, sampled bilinearly: batched and differentiable in the images and the points.

Pixel centres sit at integer coordinates (DESIGN §2): ``(x, y) = (0, 0)`` is the centre of the top-left
pixel, so a patch around an integer centre holds the raw pixel values and one around a fractional centre
blends the four neighbours; samples off the image read 0.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from etsim.errors import EtsimError

#: The patch side of DESIGN §4.
PATCH_SIZE = 31


def extract_patches(images: torch.Tensor, centers: torch.Tensor, size: int = PATCH_SIZE) -> torch.Tensor:
    """Patches (B, N, C, size, size) of ``images`` (B, C, H, W) around ``centers`` (B, N, 2) pixel (x, y).

    Patch pixel ``(i, j)`` is sampled at ``center + (j - size // 2, i - size // 2)`` with
    ``grid_sample(align_corners=True)``, zeros outside the image; ``centers`` are cast to the images' dtype.
    """
    if not isinstance(images, torch.Tensor) or images.ndim != 4 or not images.is_floating_point():
        raise EtsimError(f"images must be a floating-point (B, C, H, W) tensor, got {_describe(images)}")
    if not isinstance(centers, torch.Tensor) or centers.ndim != 3 or centers.shape[-1] != 2:
        raise EtsimError(f"centers must be a (B, N, 2) tensor of pixel (x, y), got {_describe(centers)}")
    if not centers.is_floating_point():
        raise EtsimError(f"centers must be floating-point pixel coordinates, got dtype {centers.dtype}")
    B, C, H, W = images.shape
    if centers.shape[0] != B:
        raise EtsimError(f"centers batch {centers.shape[0]} differs from images batch {B}")
    if H < 2 or W < 2:
        raise EtsimError(f"images must be at least 2 x 2 pixels to sample bilinearly, got H={H}, W={W}")
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise EtsimError(f"patch size must be a positive integer, got {size!r}")
    if centers.device != images.device:
        raise EtsimError(f"centers are on {centers.device} but images on {images.device}")
    N = centers.shape[1]
    offsets = torch.arange(size, device=images.device, dtype=images.dtype) - size // 2
    c = centers.to(images.dtype)
    x = c[..., 0, None, None] + offsets[None, None, None, :]  # (B, N, 1, size): column j
    y = c[..., 1, None, None] + offsets[None, None, :, None]  # (B, N, size, 1): row i
    x, y = torch.broadcast_tensors(x, y)
    grid = torch.stack((2 * x / (W - 1) - 1, 2 * y / (H - 1) - 1), dim=-1)  # (B, N, size, size, 2)
    out = F.grid_sample(
        images, grid.reshape(B, N * size, size, 2), mode="bilinear", padding_mode="zeros", align_corners=True
    )  # (B, C, N * size, size)
    return out.reshape(B, C, N, size, size).permute(0, 2, 1, 3, 4)


def _describe(value: object) -> str:
    """A tensor's shape and dtype, or another value's type, for error messages."""
    if isinstance(value, torch.Tensor):
        return f"shape {tuple(value.shape)}, dtype {value.dtype}"
    return type(value).__name__
