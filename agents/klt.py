"""The KLT baseline agent: Lucas-Kanade on event frames, 3D by depth lookup or stereo matching, re-detection.

The tracker is :class:`etsim.eval.baselines.KLT` wrapped in :func:`~etsim.eval.baselines.with_depth_lookup`
(mono+depth) or :func:`~etsim.eval.baselines.with_stereo_matching` (stereo). It takes event arrays; the
observation holds the step's SBT-Max tensor, which keeps the latest event of every (bin, polarity, pixel),
so :func:`~etsim.events.representations.events_from_sbt` turns it back into those events: the event
frames KLT sees then count, per pixel, the bins with an ON event minus those with an OFF event.

Features start as Shi-Tomasi corners of the reference gray frame. When fewer than ``redetect_below`` of
the slots hold a tracked feature with a usable 3D point, new corners of the current event frame (away from
the tracked ones) fill the free slots with new ids and the tracker restarts from the current step, so the
survivors keep their ids and positions. A stereo agent has no 3D at reset (no events yet).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.base import Agent, features_action
from agents.detection import corners, free_mask
from etsim.errors import EtsimError
from etsim.eval.baselines import KLT, event_image, with_depth_lookup, with_stereo_matching
from etsim.eval.trackers import PointTracker, Sensor, TrackStep
from etsim.events.representations import events_from_sbt
from etsim.events.types import to_us
from etsim.render.frame import display_gray


class KLTAgent(Agent):
    """KLT on event frames plus depth lookup (mono+depth) or stereo matching, with re-detection."""

    name = "klt"

    def __init__(
        self,
        max_features: int = 64,
        *,
        redetect_below: float = 0.5,
        min_distance_px: float = 5.0,
        max_depth_m: float = 50.0,
        window: int = 21,
        levels: int = 3,
        max_error: float = 20.0,
    ) -> None:
        if max_features < 1 or not 0 <= redetect_below <= 1 or min_distance_px <= 0 or max_depth_m <= 0:
            raise EtsimError(
                f"KLTAgent: need max_features >= 1, 0 <= redetect_below <= 1, min_distance_px > 0 and "
                f"max_depth_m > 0, got {max_features}, {redetect_below}, {min_distance_px}, {max_depth_m}"
            )
        self.max_features, self.redetect_below = max_features, redetect_below
        self.min_distance_px, self.max_depth_m = min_distance_px, max_depth_m
        self._klt = {"window": window, "levels": levels, "max_error": max_error}

    def _tracker(self) -> PointTracker:
        """A fresh 2D KLT lifted to 3D for this agent's sensor."""
        klt = KLT(**self._klt)
        return with_stereo_matching(klt) if self._sensor.baseline is not None else with_depth_lookup(klt)

    def reset(self, obs: dict[str, np.ndarray], info: dict[str, Any], sensor: Sensor) -> None:
        """Detect corners of ``obs["ref_gray"]`` and start tracking them at ``info["t"]``."""
        self._sensor, self._t = sensor, float(info["t"])
        self._ref_gray = obs["ref_gray"]
        xy = corners(display_gray(self._ref_gray), self.max_features, self.min_distance_px)
        if not len(xy):
            raise EtsimError("KLTAgent: the reference frame has no corners to track")
        self._ids = np.arange(1, len(xy) + 1, dtype=np.int64)
        self._next_id = len(xy) + 1
        self._track = self._tracker()
        self._state = self._track.init(xy, self._ref_gray, self._t, sensor, depth=obs.get("depth"))
        self._fresh = True

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> dict[str, np.ndarray]:
        """Track into this observation's events (re-detecting if too few features are left); the action."""
        if self._fresh:
            self._fresh = False
            return self._action(self._state)
        t = float(info["t"])
        t0_us, t1_us = to_us(self._t), to_us(t)
        events = events_from_sbt(obs["events"], t0_us, t1_us)
        right = events_from_sbt(obs["events_right"], t0_us, t1_us) if "events_right" in obs else None
        depth = obs.get("depth")
        self._state = self._track.step(events, t, depth=depth, events_right=right)
        self._t = t
        if self._usable(self._state).sum() < self.redetect_below * self.max_features:
            self._redetect(events, right, depth)
        return self._action(self._state)

    def _usable(self, state: TrackStep) -> np.ndarray:
        """(N,) bool: tracked (confidence > 0), a finite 3D point in front and closer than ``max_depth_m``."""
        z = state.xyz_cam[:, 2]
        finite = np.isfinite(state.xyz_cam).all(axis=1)
        return (state.confidence > 0) & finite & (np.where(finite, z, 0.0) > 0) & (z < self.max_depth_m)

    def _action(self, state: TrackStep) -> dict[str, np.ndarray]:
        """The features action of ``state``."""
        return features_action(self._ids, state.xyz_cam, self._usable(state), self.max_features)

    def _redetect(self, events: np.ndarray, right: np.ndarray | None, depth: np.ndarray | None) -> None:
        """Keep the tracked points, add corners of the current event frame, restart the tracker at ``t``."""
        keep = self._state.confidence > 0
        kept_xy, kept_ids = self._state.xy[keep], self._ids[keep]
        frame = event_image(events, self._sensor)
        mask = free_mask(frame.shape, kept_xy, self.min_distance_px)
        new = corners(frame, self.max_features - len(kept_xy), self.min_distance_px, mask)
        xy = np.concatenate([kept_xy, new])
        if not len(xy):
            return
        self._ids = np.concatenate([kept_ids, np.arange(self._next_id, self._next_id + len(new))])
        self._next_id += len(new)
        self._track = self._tracker()
        self._state = self._track.init(
            xy, self._ref_gray, self._t, self._sensor, depth=depth, events=events, events_right=right
        )
