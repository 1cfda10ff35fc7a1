"""Query detection shared by the agents: Shi-Tomasi corners away from the features already taken."""

from __future__ import annotations

import cv2
import numpy as np

#: Shi-Tomasi corner quality relative to the strongest corner, and the structure-tensor window.
CORNER_QUALITY = 0.01
CORNER_BLOCK = 3


def corners(image: np.ndarray, n: int, min_distance_px: float, mask: np.ndarray | None = None) -> np.ndarray:
    """Up to ``n`` Shi-Tomasi corners (K, 2) float64 of a uint8 image, outside ``mask == 0``."""
    if n < 1:
        return np.zeros((0, 2))
    found = cv2.goodFeaturesToTrack(
        image,
        maxCorners=n,
        qualityLevel=CORNER_QUALITY,
        minDistance=min_distance_px,
        mask=mask,
        blockSize=CORNER_BLOCK,
    )
    return np.zeros((0, 2)) if found is None else found.reshape(-1, 2).astype(np.float64)


def free_mask(
    shape: tuple[int, int], taken_xy: np.ndarray, radius_px: float, border_px: int = 0
) -> np.ndarray:
    """uint8 mask (255: free): 0 within ``radius_px`` of ``taken_xy`` and within ``border_px`` of the edge."""
    mask = np.zeros(shape, np.uint8)
    H, W = shape
    if border_px * 2 < min(H, W):
        mask[border_px : H - border_px, border_px : W - border_px] = 255
    for x, y in taken_xy:
        cv2.circle(mask, (round(x), round(y)), round(radius_px), 0, -1)
    return mask
