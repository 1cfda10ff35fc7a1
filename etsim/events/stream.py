"""Scene -> adaptive-rate renders -> events, one tracking step at a time (``etsim simulate`` and the env).

Between two tracking steps the scene is rendered as often as the image motion needs: the next render comes
when the fastest pixel will have moved ``bound_px`` (ESIM's adaptive sampling, from the exact motion field
of :mod:`etsim.render.flow`), and every tracking step is rendered exactly. Each rendered frame goes to each
rig camera's pixel model at once, so no frames are kept.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from etsim.errors import ConfigError, EtsimError
from etsim.events.pixel_model import EventSimulator
from etsim.events.types import EVENT_DTYPE
from etsim.render.flow import max_image_speed, next_render_time
from etsim.render.frame import Frame
from etsim.render.stream import FrameStream


@dataclass(frozen=True)
class Tick:
    """One render: its sim time in seconds, the frame, and each camera's events since the previous render."""

    t: float
    frame: Frame
    events: tuple[np.ndarray, ...]  # per rig camera (left, [right]), EVENT_DTYPE, time-sorted


class EventStream:
    """Renders a scene at adaptive times and feeds every rig camera's :class:`EventSimulator`.

    The time of the next render is chosen when the caller asks for the next tracking step (:meth:`until`),
    from the motion at the last render: a controller may change the rig's motion at a step
    (:meth:`etsim.sim.SceneSim.drive_rig`) and the pacing follows the new motion.
    """

    def __init__(
        self,
        stream: FrameStream,
        sensors: Sequence[EventSimulator],
        *,
        bound_px: float = 0.5,
        min_rate_hz: float = 240.0,
        max_rate_hz: float = 20000.0,
    ) -> None:
        if len(sensors) != len(stream.scene.camera_ids):
            raise EtsimError(
                f"need one sensor per rig camera ({len(stream.scene.camera_ids)}), got {len(sensors)}"
            )
        if not 0 < min_rate_hz <= max_rate_hz:
            raise ConfigError(
                f"render rates: need 0 < min_rate_hz <= max_rate_hz, got {min_rate_hz}, {max_rate_hz}"
            )
        self.stream, self.sensors = stream, list(sensors)
        self.bound_px, self.min_dt, self.max_dt = bound_px, 1.0 / max_rate_hz, 1.0 / min_rate_hz
        self._last: Frame | None = None

    @property
    def last(self) -> Frame | None:
        """The frame of the latest render (None before :meth:`start`)."""
        return self._last

    def start(self, t: float, *, feed: bool = True) -> Tick:
        """Render at ``t`` s and feed the sensors (``feed=False``: a resumed tick the sensors saw already)."""
        frame = self.stream.render_at(t)
        if feed:
            events = tuple(s.step(v.gray, t) for s, v in zip(self.sensors, frame.views, strict=True))
        else:
            events = tuple(np.zeros(0, EVENT_DTYPE) for _ in self.sensors)
        self._last = frame
        return Tick(float(t), frame, events)

    def until(self, t_stop: float) -> Iterator[Tick]:
        """Render and feed at adaptive times after the last render, up to and including ``t_stop`` s.

        A generator: consume it fully (its last tick is the one at ``t_stop``).
        """
        if self._last is None:
            raise EtsimError("EventStream.until() called before start()")
        while self._last.t < t_stop:
            speed = max_image_speed(self._last, self.stream.sim)
            t = next_render_time(
                self._last.t,
                speed,
                bound_px=self.bound_px,
                min_dt=self.min_dt,
                max_dt=self.max_dt,
                t_stop=t_stop,
            )
            yield self.start(t)
