"""Off-screen rendering: per sim tick, linear gray, RGB, metric depth, segmentation, K and T_wc."""

from etsim.render.frame import CameraView, Frame
from etsim.render.offscreen import OffscreenRenderer
from etsim.render.stream import FrameStream

__all__ = ["CameraView", "Frame", "FrameStream", "OffscreenRenderer"]
