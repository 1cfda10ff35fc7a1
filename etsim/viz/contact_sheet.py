"""A contact sheet of a scene: RGB, depth and segmentation at a few times along its trajectory."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from etsim.files import atomic_path
from etsim.render.frame import CameraView

_DEPTH_RANGE_M = (0.5, 20.0)


def depth_to_bgr(depth: np.ndarray, depth_range: tuple[float, float] = _DEPTH_RANGE_M) -> np.ndarray:
    """Colour-map depth on a log scale (near = warm); beyond the range (sky) is black."""
    lo, hi = np.log(depth_range[0]), np.log(depth_range[1])
    x = np.clip((np.log(np.maximum(depth, 1e-6)) - lo) / (hi - lo), 0, 1)
    bgr = cv2.applyColorMap((255 * (1 - x)).astype(np.uint8), cv2.COLORMAP_TURBO)
    bgr[depth >= depth_range[1]] = 0
    return bgr


def ids_to_bgr(ids: np.ndarray) -> np.ndarray:
    """A stable pseudo-random colour per id (same id, same colour in every frame); -1 is black."""
    h = (ids.astype(np.int64) * 2654435761) & 0xFFFFFF
    bgr = np.stack([(h >> 16) & 255, (h >> 8) & 255, h & 255], axis=-1).astype(np.uint8)
    bgr[ids < 0] = 0
    return bgr


def label(img: np.ndarray, text: str) -> np.ndarray:
    """``img`` with ``text`` written in its top-left corner, legible on any background."""
    img = img.copy()
    cv2.putText(img, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def contact_sheet(views: list[tuple[float, CameraView]]) -> np.ndarray:
    """One row per (time, view): RGB | depth | body segmentation, labelled; BGR uint8."""
    rows = []
    for t, v in views:
        seg = ids_to_bgr(v.body_id) if v.body_id is not None else np.zeros_like(v.rgb)
        cells = [
            label(v.rgb[..., ::-1], f"t={t:.2f}s rgb"),
            label(
                depth_to_bgr(v.depth), f"depth {np.nanmin(v.depth):.2f}-{np.percentile(v.depth, 95):.1f} m"
            ),
            label(seg, "body id"),
        ]
        rows.append(np.concatenate(cells, axis=1))
    return np.concatenate(rows, axis=0)


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write a BGR image as PNG atomically."""
    with atomic_path(path, suffix=".png") as tmp:
        if not cv2.imwrite(str(tmp), image):
            raise OSError(f"{path}: OpenCV could not write the PNG")
    return Path(path)
