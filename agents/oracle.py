"""The oracle agent: the env's ground-truth features (``info["oracle"]``), optionally with noise.

Without noise it bounds what the VO backend can do. :class:`OracleNoise` models a tracker's error in
one of three ways: metres on each coordinate, pixels drawn anew at every step, or a pixel random walk
from each feature's first sight (a tracker's drift). The pixel kinds lift the moved pixel as a
mono+depth tracker does, through the depth map, so a pixel slid off an edge takes the depth behind it.
The noise is drawn from the agent's own seed, re-seeded at every reset.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.base import Agent
from etsim.errors import EtsimError
from etsim.eval.baselines import bilinear
from etsim.eval.trackers import Sensor
from etsim.geometry import backproject, project

#: ``NOISE`` of ``oracle:NOISE``: metres (``0.005``), pixels per step (``0.5px``) or a walk (``1px@0.2s``).
_SPEC = re.compile(r"(?P<value>[0-9.eE+-]+)(?:(?P<px>px)(?:@(?P<span>[0-9.eE+-]+)s)?)?")


@dataclass(frozen=True)
class OracleNoise:
    """The error the oracle puts on its ground-truth features; all zero is the exact oracle.

    - ``metres``: Gaussian, this standard deviation on each camera-frame coordinate, new at every step.
    - ``pixels``: Gaussian, this standard deviation on each image axis, new at every step.
    - ``walk_px`` over ``walk_s`` (alone or on top of ``pixels``): each feature's pixel error is a
      Gaussian random walk that starts at zero where the feature is first sent and reaches a standard
      deviation of ``walk_px`` per axis after ``walk_s`` seconds (``walk_px * sqrt(dt / walk_s)`` per
      ``dt``). A tracker's error against a feature's first sight grows like this (E-TraMamba's does:
      docs/experiments.md).

    With pixel noise the moved pixel gets the depth map's value there (mono+depth env; a feature moved off
    the image or onto a pixel without depth is not sent that step) or, in the stereo env, which has no
    depth map, its true depth.
    """

    metres: float = 0.0
    pixels: float = 0.0
    walk_px: float = 0.0
    walk_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("metres", "pixels", "walk_px", "walk_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise EtsimError(f"OracleNoise.{name} must be a non-negative number, got {value!r}")
        if self.walk_s <= 0:
            raise EtsimError(f"OracleNoise.walk_s must be > 0 seconds, got {self.walk_s}")
        if self.metres > 0 and self.in_pixels:
            raise EtsimError("OracleNoise: metres do not combine with pixel noise (depth lookup undoes them)")

    @classmethod
    def parse(cls, text: str) -> OracleNoise:
        """``0.005`` (metres per coordinate), ``0.5px`` (pixels per step) or ``1px@0.2s`` (a walk)."""
        match = _SPEC.fullmatch(text.strip())
        try:
            value = float(match["value"]) if match else math.nan
            span = float(match["span"]) if match and match["span"] else None
        except ValueError:
            value = math.nan
        if not match or not math.isfinite(value) or value < 0 or (span is not None and not span > 0):
            raise EtsimError(
                f"oracle noise {text!r}: need a non-negative number of metres (0.005), of pixels per step "
                "(0.5px) or a pixel walk over seconds (1px@0.2s)"
            )
        if span is not None:
            return cls(walk_px=value, walk_s=span)
        return cls(pixels=value) if match["px"] else cls(metres=value)

    @property
    def in_pixels(self) -> bool:
        """Whether the noise moves pixels (and the depth map lifts them) rather than 3D points."""
        return self.pixels > 0 or self.walk_px > 0


class OracleAgent(Agent):
    """Acts with the privileged ground-truth features, perturbed by ``noise`` (:class:`OracleNoise`)."""

    name = "oracle"

    def __init__(self, noise: OracleNoise | None = None, seed: int = 0) -> None:
        self.noise = noise if noise is not None else OracleNoise()
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        self._K = np.eye(3)
        self._walks: dict[int, tuple[float, np.ndarray]] = {}  # id -> (time, pixel error) when last sent

    def reset(self, obs: dict[str, np.ndarray], info: dict[str, Any], sensor: Sensor) -> None:
        """Re-seed the noise and restart the walks, so every episode draws the same noise sequence."""
        self._rng = np.random.default_rng(self.seed)
        self._K, self._walks = sensor.K, {}

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> dict[str, np.ndarray]:
        """``info["oracle"]``, its valid points perturbed by the noise."""
        oracle = info["oracle"]
        points = np.array(oracle["points"], dtype=np.float32)
        valid = oracle["valid"].astype(bool)
        if self.noise.metres > 0:
            noise = self._rng.normal(0.0, self.noise.metres, (int(valid.sum()), 3))
            points[valid] += noise.astype(np.float32)
        if self.noise.in_pixels:
            slots = np.flatnonzero(valid)
            lifted = self._lift(oracle["ids"][slots], points[slots], float(info["t"]), obs.get("depth"))
            kept = np.isfinite(lifted).all(axis=1)
            points[slots] = np.where(kept[:, None], lifted, 0.0)
            valid[slots[~kept]] = False
        return {"ids": oracle["ids"].copy(), "points": points, "valid": valid.astype(oracle["valid"].dtype)}

    def _lift(self, ids: np.ndarray, xyz: np.ndarray, t: float, depth: np.ndarray | None) -> np.ndarray:
        """(N, 3) points at the true points' pixels moved by the noise, lifted; NaN rows: no depth there."""
        uv, z = project(self._K, xyz.astype(np.float64))
        error = np.zeros_like(uv)
        if self.noise.pixels > 0:
            error += self._rng.normal(0.0, self.noise.pixels, uv.shape)
        if self.noise.walk_px > 0:
            steps = self._rng.normal(0.0, 1.0, uv.shape)
            for j, i in enumerate(ids.tolist()):
                t_last, walk = self._walks.get(i, (t, np.zeros(2)))
                walk = walk + steps[j] * self.noise.walk_px * math.sqrt((t - t_last) / self.noise.walk_s)
                self._walks[i] = (t, walk)
                error[j] += walk
        uv = uv + error
        if depth is not None:
            z = bilinear(depth, uv)
            z = np.where(z > 0, z, np.nan)
        return backproject(self._K, uv, z)
