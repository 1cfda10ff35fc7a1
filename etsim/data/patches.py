"""Square patches around points, sampled bilinearly: batched and differentiable in the images and the points.

Pixel centres sit at integer coordinates (DESIGN §2): ``(x, y) = (0, 0)`` is the centre of the top-left
pixel, so a patch around an integer centre holds the raw pixel values and one around a fractional centre
blends the four neighbours; samples off the image read 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F

from etsim.data.patch_kernels import sample_patches
from etsim.errors import EtsimError

#: The patch side of DESIGN §4.
PATCH_SIZE = 31


def extract_patches(
    images: torch.Tensor | Sequence[torch.Tensor], centers: torch.Tensor, size: int = PATCH_SIZE
) -> torch.Tensor:
    """Patches (B, N, C, size, size) of ``images`` (B, C, H, W) around ``centers`` (B, N, 2) pixel (x, y).

    ``images`` may be several tensors (B, C_i, H, W) of one dtype: their patches come stacked along
    channels, as those of the images concatenated would, without concatenating the images. Patch pixel
    ``(i, j)`` is sampled at ``center + (j - size // 2, i - size // 2)`` as ``grid_sample`` with
    ``align_corners=True`` samples it, zeros outside the image; ``centers`` are cast to the images'
    dtype. Without gradients to carry, on the CPU, the compiled sampler runs
    (:mod:`etsim.data.patch_kernels`, the same values to float rounding).
    """
    parts = [images] if isinstance(images, torch.Tensor) else list(images)
    if not parts:
        raise EtsimError("images must be a floating-point (B, C, H, W) tensor, got an empty sequence")
    for part in parts:
        if not isinstance(part, torch.Tensor) or part.ndim != 4 or not part.is_floating_point():
            raise EtsimError(f"images must be a floating-point (B, C, H, W) tensor, got {_describe(part)}")
    B, _, H, W = parts[0].shape
    dtype, device = parts[0].dtype, parts[0].device
    for part in parts[1:]:
        if (part.shape[0], *part.shape[2:]) != (B, H, W) or part.dtype != dtype or part.device != device:
            raise EtsimError(
                f"images to stack must share B, H, W, dtype and device: {_describe(parts[0])} on {device} "
                f"against {_describe(part)} on {part.device}"
            )
    if not isinstance(centers, torch.Tensor) or centers.ndim != 3 or centers.shape[-1] != 2:
        raise EtsimError(f"centers must be a (B, N, 2) tensor of pixel (x, y), got {_describe(centers)}")
    if not centers.is_floating_point():
        raise EtsimError(f"centers must be floating-point pixel coordinates, got dtype {centers.dtype}")
    if centers.shape[0] != B:
        raise EtsimError(f"centers batch {centers.shape[0]} differs from images batch {B}")
    if H < 2 or W < 2:
        raise EtsimError(f"images must be at least 2 x 2 pixels to sample bilinearly, got H={H}, W={W}")
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise EtsimError(f"patch size must be a positive integer, got {size!r}")
    if centers.device != device:
        raise EtsimError(f"centers are on {centers.device} but images on {device}")
    c = centers.to(dtype)
    if compiled_sampling(parts, c):
        channels = sum(part.shape[1] for part in parts)
        out = torch.empty(B, c.shape[1], channels, size, size, dtype=dtype)
        c0, cn = 0, c.detach().contiguous().numpy()
        for part in parts:
            sample_patches(part.detach().contiguous().numpy(), cn, out.numpy(), c0)
            c0 += part.shape[1]
        return out
    patches = [_grid_patches(part, c, size) for part in parts]
    return torch.cat(patches, dim=2) if len(patches) > 1 else patches[0]


def compiled_sampling(images: Sequence[torch.Tensor], centers: torch.Tensor) -> bool:
    """Whether :func:`extract_patches` runs the compiled sampler: CPU float32/64, no gradient to carry."""
    tensors = [*images, centers]
    needs_grad = torch.is_grad_enabled() and any(t.requires_grad for t in tensors)
    return centers.device.type == "cpu" and centers.dtype in (torch.float32, torch.float64) and not needs_grad


def _grid_patches(images: torch.Tensor, centers: torch.Tensor, size: int) -> torch.Tensor:
    """:func:`extract_patches` of one image tensor by ``grid_sample`` (differentiable, any device)."""
    B, C, H, W = images.shape
    N = centers.shape[1]
    offsets = torch.arange(size, device=images.device, dtype=images.dtype) - size // 2
    x = centers[..., 0, None, None] + offsets[None, None, None, :]  # (B, N, 1, size): column j
    y = centers[..., 1, None, None] + offsets[None, None, :, None]  # (B, N, size, 1): row i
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
