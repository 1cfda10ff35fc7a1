"""The model configuration: every layer size of the paper's supplementary, and the CPU-sized variant."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import pydantic

from etsim.config import StrictModel, load_preset, preset_names

#: The presets shipped in ``configs/model/`` (the names of its YAML files).
PRESETS = preset_names("model")


class ModelConfig(StrictModel):
    """E-TraMamba's hyper-parameters; the defaults are the paper's mono+depth model (supplementary §A)."""

    mode: Literal["mono_depth", "stereo"] = pydantic.Field(
        "mono_depth", description="mono_depth: events + a depth map; stereo: left and right events"
    )
    backbone: Literal["mamba", "transformer"] = pydantic.Field(
        "mamba", description="refinement modules: 4-directional Mamba, or time + point attention (ablation)"
    )
    d_model: int = pydantic.Field(256, ge=8, description="token width d")
    d_state: int = pydantic.Field(32, ge=1, le=256, description="Mamba state size N")
    d_conv: int = pydantic.Field(4, ge=1, description="Mamba causal convolution width")
    expand: int = pydantic.Field(2, ge=1, description="Mamba inner width = expand * d_model")
    attention_heads: int = pydantic.Field(8, ge=1, description="heads of the Transformer backbone")
    groups: int = pydantic.Field(2, ge=1, description="refinement groups of four directional modules")
    iterations: int = pydantic.Field(2, ge=1, description="iterative refinements K")
    window: int = pydantic.Field(12, ge=2, description="sliding window w (stride w/2)")
    event_channels: int = pydantic.Field(10, ge=1, description="temporal bins x polarities per step")
    patch_size: int = pydantic.Field(31, ge=3, description="side of the event and reference patches, px")
    cnn_channels: tuple[int, ...] = pydantic.Field(
        (64, 128, 256), min_length=1, description="output channels of the patch CNN's 3x3 convolutions"
    )
    cnn_strides: tuple[int, ...] = pydantic.Field(
        (1, 1, 1), min_length=1, description="stride of each convolution (the paper: all 1)"
    )
    cnn_pool: int = pydantic.Field(
        1, ge=1, description="the patch CNN pools to a cnn_pool x cnn_pool grid (the paper: 1, global)"
    )
    corr_hidden: int = pydantic.Field(128, ge=1, description="hidden width of the correlation MLP")
    pos_hidden: int = pydantic.Field(128, ge=1, description="hidden width of the position MLP")
    fusion_hidden: int = pydantic.Field(
        512, ge=1, description="hidden width of the mono+depth (and concat stereo) fusion MLP"
    )
    head_hidden: int = pydantic.Field(128, ge=1, description="hidden width of every prediction head")
    xy_bins: int = pydantic.Field(31, ge=2, description="bins of the x and y heads")
    xy_range_px: float = pydantic.Field(12.5, gt=0, description="the x/y bins span [-range, range] px")
    disparity_bins: int = pydantic.Field(193, ge=2, description="bins of the disparity head")
    disparity_max_px: float = pydantic.Field(192.0, gt=0, description="disparity bins span [0, max] px")
    depth_range_m: tuple[float, float] = pydantic.Field(
        (0.9, 50.0), description="the depth head's clip range and the depth input's normalisation range"
    )
    affine_hidden: int = pydantic.Field(
        64, ge=1, description="hidden width of the template's affine predictor"
    )
    resample: bool = pydantic.Field(
        False,
        description="re-extract the patches at every iteration's estimates; off: once per window at the "
        "initial estimates, which is what the paper's 568 GFLOPs (24 steps, 20 points, w = 12) count",
    )
    shift_radius: int = pydantic.Field(
        0,
        ge=0,
        description="add to rho the (2r+1)^2 normalised correlations of consecutive steps' event patches at "
        "shifts up to r pooled cells (etsim.models.tokens.shift_correlation); 0: rho alone, the paper's",
    )
    shift_pool: int = pydantic.Field(2, ge=1, description="pooling of the patches for the shift correlations")
    extra_shifts: tuple[tuple[int, int], ...] = pydantic.Field(
        (),
        description="(radius, pool) of further shift correlations at other scales, each adding its "
        "(2 radius + 1)^2 inputs after the first's: finer cells for sub-pixel motion, coarser for fast",
    )
    stereo_shifts: tuple[tuple[int, int], ...] = pydantic.Field(
        (),
        description="stereo: (radius, pool) of correlations of the left and right event patches along the "
        "row (etsim.models.tokens.stereo_correlation), each adding 2 radius + 1 inputs after the shift "
        "correlations: the disparity's evidence; (): none, the paper's",
    )
    warmup: bool = pydantic.Field(
        False,
        description="the tracker first refines [0, 2), [0, 4), ... [0, w/2) (etsim.train.windows."
        "window_ending_at), each new step at most 2 steps of motion from an estimate; off: the partial "
        "window [0, w/2) alone, every step from the queries",
    )
    disparity_prior_px: float = pydantic.Field(
        4.0,
        gt=0,
        description="width of the disparity head's Gaussian prior around the current disparity (BinHead); "
        "its truncation at 0 px moves small disparities up by itself (4: +1.8 px at 2 px, +0.7 at 5; 1: "
        "+0.01 at 2), so configs for small disparities set 1; 4: what stereo stages 1-3 trained with",
    )
    stereo_fusion: Literal["sum", "concat"] = pydantic.Field(
        "sum",
        description="stereo tokens: sum, the paper's MLP over [local + corr + ref + pos, its right twin]; "
        "concat, the mono+depth fusion's [local, corr, ref] plus the right view's local + position, MLP, "
        "plus pos (so a mono+depth model's weights can start it: etsim.train.transfer)",
    )
    position_encoding: bool = pydantic.Field(True, description="add the position MLP (ablation: off)")
    temporal_encoding: bool = pydantic.Field(
        False, description="add a learned per-step embedding of the window (the paper's ablation; off)"
    )

    @pydantic.model_validator(mode="after")
    def _consistent(self) -> ModelConfig:
        if len(self.cnn_strides) != len(self.cnn_channels):
            raise ValueError(
                f"cnn_strides has {len(self.cnn_strides)} entries but cnn_channels {len(self.cnn_channels)}"
            )
        if self.window % 2:
            raise ValueError(f"window must be even (stride window/2), got {self.window}")
        if self.patch_size % 2 == 0:
            raise ValueError(f"patch_size must be odd (a centre pixel), got {self.patch_size}")
        if self.backbone == "transformer" and self.d_model % self.attention_heads:
            raise ValueError(
                f"d_model {self.d_model} is not divisible by attention_heads {self.attention_heads}"
            )
        for radius, pool in self.shift_scales:
            cells = self.patch_size // pool
            if radius < 1 or pool < 1 or cells - 2 * radius < 1:
                raise ValueError(
                    f"shift correlation (radius {radius}, pool {pool}) needs radius, pool >= 1 and overlap "
                    f"in a {self.patch_size} px patch ({cells} cells: radius at most {(cells - 1) // 2})"
                )
        for radius, pool in self.stereo_shifts:
            cells = self.patch_size // pool
            if not self.stereo or radius < 1 or pool < 1 or cells - 2 * radius < 1:
                raise ValueError(
                    f"stereo correlation (radius {radius}, pool {pool}) needs the stereo mode, radius, "
                    f"pool >= 1 and overlap in a {self.patch_size} px patch ({cells} cells)"
                )
        lo, hi = self.depth_range_m
        if not 0 < lo < hi:
            raise ValueError(f"depth_range_m must be 0 < lo < hi, got {self.depth_range_m}")
        return self

    @property
    def stereo(self) -> bool:
        """Whether the model takes a right camera (else a depth map)."""
        return self.mode == "stereo"

    @property
    def shift_scales(self) -> list[tuple[int, int]]:
        """(radius, pool) of every shift correlation the tokens carry, in their input order."""
        return ([(self.shift_radius, self.shift_pool)] if self.shift_radius else []) + list(self.extra_shifts)

    @property
    def input_channels(self) -> int:
        """Channels of the event patch CNN's input: the events, plus normalised depth for mono+depth."""
        return self.event_channels + (0 if self.stereo else 1)


def load_model_config(ref: str | Path) -> ModelConfig:
    """A preset name (:data:`PRESETS`, the files of ``configs/model/``) or the path of a model YAML."""
    return load_preset(ModelConfig, ref, "model")
