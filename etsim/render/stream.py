"""A streaming renderer: advance the sim clock, render each rig camera, one tick at a time."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from etsim.errors import ConfigError
from etsim.render.frame import CameraView, Frame, linear_gray
from etsim.render.offscreen import OffscreenRenderer
from etsim.scene.build import BuiltScene
from etsim.sim import SceneSim

#: Most ticks one run may have: their times alone are 8 bytes each (80 MB here), and each tick is a render
#: (10**7 of them are 2.8 h of sim time at 1 kHz, 7.2 TB of raw gray and depth at 346 x 260).
MAX_TICKS = 10**7


def tick_count(seconds: float, rate: float) -> int:
    """The number of ticks ``k / rate`` in ``[0, seconds]``; a ConfigError past :data:`MAX_TICKS`."""
    if not (rate > 0 and np.isfinite(rate)):
        raise ConfigError(f"rate: must be a positive number of Hz, got {rate}")
    if not (seconds > 0 and np.isfinite(seconds)):
        raise ConfigError(f"seconds: must be positive, got {seconds}")
    n = seconds * rate + 1
    if n > MAX_TICKS:
        raise ConfigError(
            f"{seconds:g} s at {rate:g} Hz is {n:.4g} ticks, over the cap of {MAX_TICKS:,} per run "
            f"(their times alone would take {n * 8 / 2**30:.3g} GiB); shorten the run or lower the rate"
        )
    return round(seconds * rate) + 1


def tick_times(seconds: float, rate: float) -> np.ndarray:
    """Render times ``k / rate`` covering ``[0, seconds]`` inclusive (float64 s); see :func:`tick_count`."""
    return np.arange(tick_count(seconds, rate)) / rate


class FrameStream:
    """Renders a built scene at sim times the caller chooses (a fixed rate now, adaptive later).

    ``segmentation=True`` adds a second pass per camera for geom and body ids.
    """

    def __init__(self, scene: BuiltScene, *, segmentation: bool = False) -> None:
        self.scene = scene
        self.sim = SceneSim(scene)
        self.segmentation = segmentation
        self._renderer: OffscreenRenderer | None = None

    @property
    def renderer(self) -> OffscreenRenderer:
        """The GL renderer, created on first use (inside the process that renders)."""
        if self._renderer is None:
            self._renderer = OffscreenRenderer(self.scene.model, self.scene.width, self.scene.height)
        return self._renderer

    def render_at(self, t: float) -> Frame:
        """Advance the sim to ``t`` seconds and render every rig camera."""
        self.sim.advance_to(t)
        views = tuple(self._view(i) for i in range(len(self.scene.camera_ids)))
        return Frame(t=float(t), views=views)

    def _view(self, index: int) -> CameraView:
        cam_id = self.scene.camera_ids[index]
        rgb, depth = self.renderer.render(self.sim.data, cam_id)
        geom_id = body_id = None
        if self.segmentation:
            geom_id = self.renderer.render_segmentation(self.sim.data, cam_id)
            body_id = np.where(geom_id >= 0, self.scene.model.geom_bodyid[np.maximum(geom_id, 0)], -1)
            body_id = body_id.astype(np.int32)
        return CameraView(
            gray=linear_gray(rgb),
            rgb=rgb,
            depth=depth,
            K=self.scene.K,
            T_wc=self.sim.camera_pose(index),
            geom_id=geom_id,
            body_id=body_id,
        )

    def frames(self, times: np.ndarray) -> Iterator[Frame]:
        """Render at each of the non-decreasing ``times`` in turn."""
        for t in times:
            yield self.render_at(float(t))

    def close(self) -> None:
        """Release the GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> FrameStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
