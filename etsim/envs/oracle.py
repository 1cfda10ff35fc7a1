"""Ground-truth features for ``info["oracle"]``: body-attached points in a fixed number of slots.

At reset the slots are filled with points detected in the first view (:func:`etsim.tracks.ground_truth.
detect_candidates`) and anchored on their bodies; every step observes them exactly
(:func:`etsim.tracks.ground_truth.observe`: camera-frame position and visibility). When fewer than a share
of the slots is visible, each slot whose point is not visible gets a newly detected point with a new id,
so an episode that travels far keeps features. Ids count from 1; empty slots hold id 0, never valid.
"""

from __future__ import annotations

import numpy as np

from etsim.envs.config import OracleConfig
from etsim.render.frame import Frame
from etsim.sim import SceneSim
from etsim.tracks.ground_truth import BodyPoints, body_poses, detect_candidates, observe


class OracleFeatures:
    """``max_features`` slots of ground-truth body points, observed and refilled per tracking step."""

    def __init__(self, max_features: int, config: OracleConfig) -> None:
        self.max_features, self.config = max_features, config
        self._ids = np.zeros(max_features, np.int64)  # (M,), 0: empty slot
        self._body = np.zeros(max_features, np.int32)  # (M,) MuJoCo body ids
        self._local = np.zeros((max_features, 3))  # (M, 3) m, in the body frame
        self._next_id = 1

    def reset(self, frame: Frame, sim: SceneSim, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Empty every slot, fill them from ``frame`` (rendered at the sim's time) and return the features."""
        self._ids[:] = 0
        self._next_id = 1
        self._fill(np.arange(self.max_features), frame, sim, rng)
        return self.features(frame, sim, rng)

    def features(self, frame: Frame, sim: SceneSim, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """This step's ``{"ids" (M,) int64, "points" (M, 3) float32 camera-frame m, "valid" (M,) int8}``.

        Refills the slots that are not visible first when too few are (module docstring).
        """
        cam, visible = self._observe(frame, sim)
        if visible.sum() < self.config.refill_below * self.max_features:
            self._fill(np.flatnonzero(~visible), frame, sim, rng)
            cam, visible = self._observe(frame, sim)
        return {
            "ids": self._ids.copy(),
            "points": np.where(visible[:, None], cam, 0.0).astype(np.float32),
            "valid": visible.astype(np.int8),
        }

    def _observe(self, frame: Frame, sim: SceneSim) -> tuple[np.ndarray, np.ndarray]:
        """Camera-frame points (M, 3) and visibility (M,) of every slot; empty slots are not visible."""
        obs = observe(BodyPoints(self._body, self._local), body_poses(sim), [frame.left])
        return obs.cam, obs.visible & (self._ids > 0)

    def _fill(self, slots: np.ndarray, frame: Frame, sim: SceneSim, rng: np.random.Generator) -> None:
        """Put newly detected points of ``frame`` with new ids into ``slots`` (as many as are found)."""
        xy = detect_candidates(frame.left, len(slots), rng, border_px=self.config.border_px)
        if not len(xy):
            return
        points = BodyPoints.anchor(frame.left, xy, body_poses(sim))
        used = slots[: len(points)]
        self._body[used], self._local[used] = points.body_id, points.local
        self._ids[used] = np.arange(self._next_id, self._next_id + len(used))
        self._next_id += len(used)
