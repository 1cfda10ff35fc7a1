"""What one render tick yields, and the conversion of 8-bit display RGB to linear gray intensity."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: Rec. 709 / sRGB luminance weights, applied to linear RGB.
LUMA_WEIGHTS = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


def _srgb_decode_lut() -> np.ndarray:
    """Linear intensity of each 8-bit sRGB code (the IEC 61966-2-1 transfer function)."""
    c = np.arange(256, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


#: (256,) table: linear intensity of each 8-bit code, applied per channel by ``cv2.LUT``.
_DECODE_LUT = _srgb_decode_lut().astype(np.float32)


def linear_gray(rgb: np.ndarray) -> np.ndarray:
    """Linear luminance in [0, 1], float32 (H, W), of display-encoded (sRGB) uint8 RGB (H, W, 3).

    The framebuffer holds display values, as any renderer's output meant for a screen; the event
    simulator needs intensity proportional to radiance, so the sRGB curve is undone first.
    """
    linear = cv2.LUT(np.ascontiguousarray(rgb), _DECODE_LUT)  # (H, W, 3) float32
    return cv2.transform(linear, LUMA_WEIGHTS[None, :])


def display_gray(gray: np.ndarray) -> np.ndarray:
    """Linear gray (H, W) in [0, 1] as a display-encoded uint8 image (gamma 1/2.2), as a screen shows it.

    What corner detectors and people see of a linear image: the encoding spreads dark texture over the
    8-bit range.
    """
    return np.round(255.0 * np.clip(gray, 0.0, 1.0) ** (1 / 2.2)).astype(np.uint8)


@dataclass(frozen=True)
class CameraView:
    """One camera's images at one tick (row 0 is the top of the image)."""

    gray: np.ndarray  # (H, W) float32, linear intensity in [0, 1]
    rgb: np.ndarray  # (H, W, 3) uint8, display-encoded
    depth: np.ndarray  # (H, W) float32, planar z in metres; the far plane where nothing was hit
    K: np.ndarray  # (3, 3) float64
    T_wc: np.ndarray  # (4, 4) float64, OpenCV camera -> world
    geom_id: np.ndarray | None = None  # (H, W) int32, -1 where no geom
    body_id: np.ndarray | None = None  # (H, W) int32, -1 where no geom


@dataclass(frozen=True)
class Frame:
    """Everything rendered at sim time ``t``: the left view, and the right one for a stereo rig."""

    t: float  # seconds of sim time
    views: tuple[CameraView, ...]

    @property
    def left(self) -> CameraView:
        """The left (or only) camera."""
        return self.views[0]

    @property
    def right(self) -> CameraView:
        """The right camera of a stereo rig."""
        if len(self.views) < 2:
            raise AttributeError("this frame comes from a mono rig: it has no right view")
        return self.views[1]
