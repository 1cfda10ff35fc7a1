"""Parameters of the pixel model (v2e's names and meanings), their presets, per-sequence randomisation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pydantic

from etsim.config import StrictModel, load_preset, preset_names

#: The presets shipped in ``configs/events/`` (the names of its YAML files).
PRESETS = preset_names("events")


class EventConfig(StrictModel):
    """One DVS pixel array's parameters; thresholds in log-intensity units, rates per pixel.

    v2e's per-frame leak jitter is left out on purpose: it draws one N(0, 1) per frame whatever the
    frame interval, so its effect vanishes as the render rate grows and has no physical limit.
    """

    pos_thres: float = pydantic.Field(0.2, gt=0, description="nominal ON threshold (log units)")
    neg_thres: float = pydantic.Field(0.2, gt=0, description="nominal OFF threshold (log units)")
    sigma_thres: float = pydantic.Field(0.03, ge=0, description="std of the frozen per-pixel mismatch")
    threshold_range: tuple[float, float] | None = pydantic.Field(
        None, description="for training: each sequence draws its nominal ON and OFF thresholds from U(lo, hi)"
    )
    cutoff_hz: float = pydantic.Field(
        300.0, ge=0, description="photoreceptor 3 dB cutoff at full intensity (0 = no low-pass)"
    )
    filter_tolerance: float = pydantic.Field(
        0.01,
        gt=0,
        le=1,
        description="largest gap, in thresholds, between the low-pass output and the pieces it is cut into",
    )
    leak_rate_hz: float = pydantic.Field(0.01, ge=0, description="mean leak (ON noise) event rate per pixel")
    leak_rate_cov_decades: float = pydantic.Field(
        0.1, ge=0, description="log10 std of the per-pixel leak rate"
    )
    shot_noise_rate_hz: float = pydantic.Field(
        0.001, ge=0, description="ON+OFF shot-noise rate per pixel in the dark (x0.25 at full intensity)"
    )
    hot_pixel_fraction: float = pydantic.Field(0.0, ge=0, le=1, description="share of pixels that are hot")
    hot_pixel_rate_hz: float = pydantic.Field(100.0, ge=0, description="ON event rate of a hot pixel")
    refractory_period_s: float = pydantic.Field(
        0.0005, ge=0, le=0.1, description="dead time after each event; the reference resets at its end"
    )
    linlog_knee_dn: float = pydantic.Field(
        20.0, gt=1, description="lin-log knee on the 0-255 scale: linear below, logarithmic above"
    )
    random_initial_reference: bool = pydantic.Field(
        True, description="start each pixel's reference anywhere between its thresholds (desynchronises)"
    )

    @pydantic.field_validator("threshold_range")
    @classmethod
    def _range_ordered(cls, value: tuple[float, float] | None) -> tuple[float, float] | None:
        if value is not None and not 0 < value[0] <= value[1]:
            raise ValueError(f"threshold_range must be 0 < lo <= hi, got {list(value)}")
        return value

    @pydantic.field_validator("refractory_period_s")
    @classmethod
    def _whole_microseconds(cls, value: float) -> float:
        if abs(value * 1e6 - round(value * 1e6)) > 1e-6:
            raise ValueError(f"refractory_period_s must be a whole number of microseconds, got {value}")
        return value

    @property
    def refractory_us(self) -> int:
        """The refractory period in integer microseconds, the unit of event timestamps."""
        return round(self.refractory_period_s * 1e6)

    def for_sequence(self, rng: np.random.Generator) -> EventConfig:
        """This config with its nominal thresholds drawn from ``threshold_range`` (unchanged without one)."""
        if self.threshold_range is None:
            return self
        lo, hi = self.threshold_range
        pos, neg = rng.uniform(lo, hi, size=2)
        update = {"pos_thres": float(pos), "neg_thres": float(neg), "threshold_range": None}
        return self.model_copy(update=update)


def load_event_config(ref: str | Path) -> EventConfig:
    """A preset name (``clean``, ``default``, ``noisy``, ``train``) or the path of an event config YAML."""
    return load_preset(EventConfig, ref, "events")
