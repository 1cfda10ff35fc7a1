"""The training configuration (``configs/train/*.yaml``): data, model, optimiser, schedule, checkpoints."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import pydantic

from etsim.config import StrictModel, load_preset, preset_names

#: The presets shipped in ``configs/train/`` (the names of its YAML files).
PRESETS = preset_names("train")


class TrainConfig(StrictModel):
    """What ``etsim train`` runs; optimiser defaults are the paper's (AdamW 1e-4, wd 5e-4, cosine to 1e-6)."""

    model: str = pydantic.Field("small_mono", description="model preset name or model config YAML path")
    dataset: str = pydantic.Field(description="dataset directory (relative paths: to the working directory)")
    split: str = pydantic.Field("train", description="the split to train on")
    val_scenes: int = pydantic.Field(
        3, ge=0, description="scenes of the split held out for validation (the last ones by name)"
    )
    epochs: int = pydantic.Field(30, ge=1)
    batch_size: int = pydantic.Field(
        16, ge=1, description="windows (sequences, unrolled) per optimiser step, over all processes"
    )
    lr: float = pydantic.Field(1e-4, gt=0)
    lr_min: float = pydantic.Field(1e-6, ge=0, description="the cosine schedule's final learning rate")
    weight_decay: float = pydantic.Field(
        5e-4, ge=0, description="AdamW decay (not on A_log, D, norms, biases)"
    )
    grad_clip: float = pydantic.Field(1.0, gt=0, description="gradient norm clip")
    points: int = pydantic.Field(16, ge=1, description="points per training window")
    init_noise_px: float = pydantic.Field(1.0, ge=0, description="noise of the simulated previous window")
    disparity_noise_px: float = pydantic.Field(1.0, ge=0, description="noise of the initial disparities")
    flip: bool = pydantic.Field(True, description="horizontal-flip augmentation (mono+depth only)")
    flip_vertical: bool = pydantic.Field(
        False, description="vertical-flip augmentation (either mode; etsim.train.windows._mirror)"
    )
    disparity_shift_px: int = pydantic.Field(
        0,
        ge=0,
        description="stereo: every item's right view moved by a whole number of pixels drawn from [-k, k], "
        "its disparities and 3D targets with it (etsim.train.windows._shift_disparity); 0: off",
    )
    motion_loss_weight: float = pydantic.Field(
        0.0,
        ge=0,
        description="weight of an L1 loss on each step's 2D motion beside the paper's terms "
        "(etsim.models.loss.LossWeights.motion); 0: the paper's loss",
    )
    transpose: bool = pydantic.Field(
        False,
        description="mono+depth: every batch, with probability 1/2, transposed (x and y swapped; "
        "etsim.train.windows.transpose_batch), so that vertical motion is trained as often as horizontal",
    )
    unroll: bool = pydantic.Field(
        False,
        description="train on whole sequences through the tracker's window schedule, each window starting "
        "from the model's own estimates (etsim.train.unroll); else on single windows started from the truth",
    )
    unroll_steps: int = pydantic.Field(
        24, ge=2, description="steps of each unrolled sequence (from its first)"
    )
    time_strides: tuple[int, ...] = pydantic.Field(
        (1,),
        min_length=1,
        description="unrolled: every training sequence once at each stride s, its every s-th step with the "
        "events of s steps merged into one (etsim.events.representations.merge_sbt_max): a camera s times "
        "faster; (1,): as recorded",
    )
    warmup: bool | None = pydantic.Field(
        None,
        description="set the model config's warmup for this run (stage 2 turns the warm-up windows on); "
        "None: the model config's",
    )
    resample: bool | None = pydantic.Field(
        None,
        description="set the model config's resample for this run (stage 5 re-reads the patches at every "
        "iteration's estimates); None: the model config's",
    )
    iterations: int | None = pydantic.Field(
        None,
        ge=1,
        description="set the model config's iterations K for this run (a single refinement runs the model "
        "at about half the cost per window); None: the model config's",
    )
    init_from: str | None = pydantic.Field(
        None,
        description="a model.pt whose weights start the run (same model config, or a mono_depth model "
        "for a stereo run: etsim.train.transfer)",
    )
    seed: int = pydantic.Field(0, ge=0)
    amp: Literal["auto", "off", "bf16"] = pydantic.Field(
        "auto", description="autocast: auto = bfloat16 on CUDA, off on the CPU"
    )
    device: str = pydantic.Field("auto", description="auto (cuda if available), cpu or cuda[:i]")
    workers: int = pydantic.Field(0, ge=0, description="DataLoader workers (windows are cached in memory)")
    checkpoint_every: int = pydantic.Field(25, ge=1, description="optimiser steps between last.pt saves")

    @pydantic.model_validator(mode="after")
    def _consistent(self) -> TrainConfig:
        if self.lr_min > self.lr:
            raise ValueError(f"lr_min {self.lr_min} is above lr {self.lr}")
        if any(s < 1 for s in self.time_strides) or len(set(self.time_strides)) < len(self.time_strides):
            raise ValueError(f"time_strides must be distinct and >= 1, got {list(self.time_strides)}")
        if self.time_strides != (1,) and not self.unroll:
            raise ValueError(f"time_strides {list(self.time_strides)} needs unroll: true (whole sequences)")
        return self


def load_train_config(ref: str | Path) -> TrainConfig:
    """A preset name (``small_mono``, ...) or the path of a training config YAML."""
    return load_preset(TrainConfig, ref, "train")
