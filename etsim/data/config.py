"""What a generated dataset holds: scene count and kinds, sensor, motion, candidates, selection."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import pydantic

from etsim.config import StrictModel, load_preset
from etsim.data.selection import SelectionConfig

SceneKind = Literal["room", "tabletop", "outdoor", "objects"]


class DatasetConfig(StrictModel):
    """One EvD-style dataset; scene ``i`` comes from ``seed`` and ``i`` alone (deterministic, resumable)."""

    name: str = pydantic.Field(pattern=r"^[A-Za-z0-9_-]+$", description="prefix of scene ids")
    seed: int = pydantic.Field(0, ge=0, description="base seed of the scene specs and sensors")
    train_scenes: int = pydantic.Field(ge=0)
    test_scenes: int = pydantic.Field(ge=0)
    kinds: tuple[SceneKind, ...] = pydantic.Field(
        ("room", "tabletop", "outdoor", "objects"), min_length=1, description="cycled over scene indices"
    )
    camera: Literal["mono", "stereo"] = "stereo"
    width: int = pydantic.Field(346, ge=32, le=4096)
    height: int = pydantic.Field(260, ge=32, le=4096)
    seconds: float = pydantic.Field(gt=0, description="sim seconds per scene")
    tracking_rate: float = pydantic.Field(240.0, gt=0, description="Hz of the tracking steps")
    motion_scale: float = pydantic.Field(
        4.0, gt=0, description="scales the rig speed bounds (accelerations by its square): EvD moves fast"
    )
    events: str = pydantic.Field("train", description="event preset name or config path")
    bound_px: float = pydantic.Field(0.5, gt=0, description="largest image motion between renders")
    max_render_rate_hz: float = pydantic.Field(20000.0, gt=0)
    candidates: int = pydantic.Field(120, ge=1, description="candidate points detected per start step")
    uniform_share: float = pydantic.Field(0.3, ge=0, le=1, description="share of candidates placed uniformly")
    depth_tol_m: float = pydantic.Field(
        0.02, gt=0, description="visibility: rendered vs point depth, absolute"
    )
    depth_tol_rel: float = pydantic.Field(0.01, ge=0, description="visibility: same, relative to depth")
    selection: SelectionConfig = SelectionConfig()

    @pydantic.model_validator(mode="after")
    def _some_scenes(self) -> DatasetConfig:
        if self.train_scenes + self.test_scenes == 0:
            raise ValueError("train_scenes + test_scenes must be at least 1")
        return self

    @property
    def n_scenes(self) -> int:
        """Scenes in all splits."""
        return self.train_scenes + self.test_scenes

    def split_of(self, index: int) -> str:
        """Splits are by scene: the first ``train_scenes`` indices train, the rest test."""
        return "train" if index < self.train_scenes else "test"

    def scene_id(self, index: int) -> str:
        """The id (and file stem) of scene ``index``."""
        return f"{self.name}_{index:04d}"


def load_dataset_config(ref: str | Path) -> DatasetConfig:
    """A bundled dataset config (ci, small, small_test, medium, medium2, evd) or a YAML file's path."""
    return load_preset(DatasetConfig, ref, "dataset")
