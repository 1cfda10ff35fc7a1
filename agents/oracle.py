"""The oracle agent: the env's ground-truth features (``info["oracle"]``), optionally with Gaussian noise.

Without noise it bounds what the VO backend can do; with ``noise_m`` it shows how VO degrades with the
3D error of a tracker. The noise is drawn from the agent's own seed, re-seeded at every reset.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.base import Agent
from etsim.errors import EtsimError
from etsim.eval.trackers import Sensor


class OracleAgent(Agent):
    """Acts with the privileged ground-truth features, each coordinate + ``N(0, noise_m)`` metres."""

    name = "oracle"

    def __init__(self, noise_m: float = 0.0, seed: int = 0) -> None:
        if not (np.isfinite(noise_m) and noise_m >= 0):
            raise EtsimError(f"OracleAgent: noise_m must be a non-negative number of metres, got {noise_m}")
        self.noise_m, self.seed = float(noise_m), int(seed)
        self._rng = np.random.default_rng(self.seed)

    def reset(self, obs: dict[str, np.ndarray], info: dict[str, Any], sensor: Sensor) -> None:
        """Re-seed the noise, so every episode draws the same noise sequence."""
        self._rng = np.random.default_rng(self.seed)

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> dict[str, np.ndarray]:
        """``info["oracle"]``, its valid points perturbed when ``noise_m`` > 0."""
        oracle = info["oracle"]
        points = np.array(oracle["points"], dtype=np.float32)
        if self.noise_m > 0:
            valid = oracle["valid"].astype(bool)
            points[valid] += self._rng.normal(0.0, self.noise_m, (int(valid.sum()), 3)).astype(np.float32)
        return {"ids": oracle["ids"].copy(), "points": points, "valid": oracle["valid"].copy()}
