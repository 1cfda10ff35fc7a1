"""What an EventVO environment is set to: sensor, clock, episode, action mode, pilot, noise, termination.

Loaded from a YAML file, a plain dict or nothing (the bundled ``configs/env/default.yaml``), validated on
load: an unknown key or a bad value is an error that names it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from etsim.config import StrictModel, load_yaml_model, validate
from etsim.errors import ConfigError
from etsim.resources import data_dir
from etsim.vo.odometry import OdometryConfig


class RenderRateConfig(StrictModel):
    """Adaptive rendering between tracking steps (:class:`etsim.events.stream.EventStream`)."""

    bound_px: float = Field(0.5, gt=0, description="largest image motion between two renders, pixels")
    min_rate_hz: float = Field(240.0, gt=0, description="render at least this often")
    max_rate_hz: float = Field(20000.0, gt=0, description="render at most this often")

    @model_validator(mode="after")
    def _ordered(self) -> RenderRateConfig:
        if self.min_rate_hz > self.max_rate_hz:
            raise ValueError(
                f"min_rate_hz ({self.min_rate_hz}) must not exceed max_rate_hz ({self.max_rate_hz})"
            )
        return self


class DepthNoiseConfig(StrictModel):
    """The depth sensor of the mono+depth observation: ``Z (1 + N(0, rel_sigma))``, then dropout to 0."""

    rel_sigma: float = Field(0.0, ge=0, le=0.5, description="std of the multiplicative Gaussian factor")
    dropout: float = Field(0.0, ge=0, lt=1, description="share of pixels that read 0 (no measurement)")


class PilotConfig(StrictModel):
    """How the rig moves: steered along the scene's trajectory from the estimated pose, or replayed."""

    mode: Literal["closed_loop", "open_loop"] = "closed_loop"
    max_speed_m_s: float = Field(3.0, gt=0, description="largest commanded speed")
    max_angular_speed_deg_s: float = Field(360.0, gt=0, description="largest commanded turn rate")
    correction_time_s: float = Field(
        0.25,
        ge=0,
        description="time constant of the closed loop's correction of the estimated offset from the "
        "reference (0: all of it in one step, deadbeat)",
    )


class OracleConfig(StrictModel):
    """The ground-truth features of ``info["oracle"]``: body-attached points, refilled when lost."""

    refill_below: float = Field(
        0.75, ge=0, le=1, description="detect new points when fewer than this share of the slots is visible"
    )
    border_px: int = Field(2, ge=0, description="new points lie at least this far from the image edge")


class TerminationConfig(StrictModel):
    """When an episode ends early: too much drift, or the camera outside the scene."""

    max_drift_m: float = Field(1.0, gt=0, description="position error of the estimate that ends the episode")
    bounds_margin_m: float = Field(
        0.5, ge=0, description="scene bounds: the box around the reference path grown by this much"
    )


class EnvConfig(StrictModel):
    """One EventVO environment (``etsim/EventVO-v0`` mono+depth, ``etsim/EventVOStereo-v0`` stereo)."""

    width: int = Field(346, ge=16, le=4096, description="image width, pixels (replaces the scene's)")
    height: int = Field(260, ge=16, le=4096, description="image height, pixels (replaces the scene's)")
    tracking_rate_hz: float = Field(240.0, gt=0, description="steps per sim second")
    episode_seconds: float = Field(10.0, gt=0, description="sim seconds until truncation")
    max_features: int = Field(64, ge=3, le=4096, description="M: feature slots of an action")
    action_mode: Literal["features", "pose"] = "features"
    events: str = Field("default", description="event preset name or event config YAML path")
    render: RenderRateConfig = RenderRateConfig()
    depth_noise: DepthNoiseConfig = DepthNoiseConfig()
    odometry: OdometryConfig = OdometryConfig()
    pilot: PilotConfig = PilotConfig()
    oracle: OracleConfig = OracleConfig()
    termination: TerminationConfig = TerminationConfig()

    @property
    def n_steps(self) -> int:
        """Tracking steps in a whole episode."""
        return round(self.episode_seconds * self.tracking_rate_hz)

    @model_validator(mode="after")
    def _two_steps(self) -> EnvConfig:
        if round(self.episode_seconds * self.tracking_rate_hz) < 2:
            raise ValueError(
                f"episode_seconds x tracking_rate_hz must give at least 2 steps, got "
                f"{self.episode_seconds} x {self.tracking_rate_hz}"
            )
        if self.action_mode == "features" and self.max_features < self.odometry.min_inliers:
            raise ValueError(
                f"max_features {self.max_features} is below odometry.min_inliers "
                f"{self.odometry.min_inliers}: the VO could never fit a step"
            )
        return self


def default_config_path() -> Path:
    """The bundled ``configs/env/default.yaml``."""
    return data_dir("configs") / "env" / "default.yaml"


def load_env_config(ref: EnvConfig | dict[str, Any] | str | Path | None = None) -> EnvConfig:
    """An :class:`EnvConfig` from itself, a dict, a YAML path, or None (the bundled default)."""
    if isinstance(ref, EnvConfig):
        return ref
    if isinstance(ref, dict):
        return validate(EnvConfig, ref, "env config")
    if ref is None:
        return load_yaml_model(EnvConfig, default_config_path())
    if isinstance(ref, str | Path):
        return load_yaml_model(EnvConfig, ref)
    raise ConfigError(
        f"env config: expected an EnvConfig, a dict, a YAML path or None, got {type(ref).__name__}"
    )
