"""The validated scene spec: what a YAML file in ``scenes/`` may say, and nothing else.

Every field has a unit in its name or docstring. A spec is complete: building it needs no other
randomness, so the same YAML always gives the same MuJoCo model.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from etsim.config import StrictModel

Vec3 = tuple[float, float, float]
PositiveVec3 = tuple[
    Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]
]
Colour = tuple[
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
]
Quat = tuple[float, float, float, float]


class TextureSpec(StrictModel):
    """A procedural, seamlessly tiling texture (see :mod:`etsim.scene.textures`)."""

    kind: Literal["pink", "speckle", "checker", "blobs", "stripes", "mix"]
    seed: int = Field(ge=0)
    size: int = Field(512, ge=16, le=4096, description="texture side in texels")
    scale: float = Field(1.0, gt=0, le=16)
    contrast: float = Field(0.8, gt=0, le=1)
    mean: float = Field(0.5, gt=0, lt=1)
    tint: tuple[
        Annotated[float, Field(ge=0, le=2)],
        Annotated[float, Field(ge=0, le=2)],
        Annotated[float, Field(ge=0, le=2)],
    ] = (1.0, 1.0, 1.0)
    octaves: int = Field(3, ge=1, le=6)


class MaterialSpec(StrictModel):
    """A textured, mostly diffuse surface; low specularity keeps events from highlights rare."""

    texture: str
    texture_size_m: float = Field(1.0, gt=0, description="world size of one texture tile, metres")
    specular: float = Field(0.05, ge=0, le=1)
    shininess: float = Field(0.1, ge=0, le=1)


class StaticMotion(StrictModel):
    """The object does not move."""

    kind: Literal["static"] = "static"


class PathMotion(StrictModel):
    """A mocap-driven rigid body on a closed smooth path through world waypoints, spinning about an axis."""

    kind: Literal["path"]
    waypoints: list[Vec3] = Field(min_length=1, description="world positions, metres; 1 = spin in place")
    spin_axis: Vec3 = (0.0, 0.0, 1.0)
    spin_rate_deg_s: float = 0.0
    max_speed: float = Field(0.5, gt=0, description="m/s")
    max_accel: float = Field(1.0, gt=0, description="m/s^2")

    @model_validator(mode="after")
    def _check(self) -> PathMotion:
        if len(self.waypoints) == 2:
            raise ValueError("waypoints: give 1 (spin in place) or at least 3 (closed path), not 2")
        if np.linalg.norm(self.spin_axis) == 0:
            raise ValueError("spin_axis: must not be the zero vector")
        return self


class FreeMotion(StrictModel):
    """A free body under MuJoCo physics, starting with the given velocities."""

    kind: Literal["free"]
    linear_velocity: Vec3 = (0.0, 0.0, 0.0)  # m/s, world frame
    angular_velocity_deg_s: Vec3 = (0.0, 0.0, 0.0)  # world frame
    density: float = Field(500.0, gt=0, description="kg/m^3")


Motion = Annotated[StaticMotion | PathMotion | FreeMotion, Field(discriminator="kind")]


class ObjectSpec(StrictModel):
    """One piece of geometry: a trimesh-made mesh with texture coordinates, placed in the world."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_\-]+$")
    shape: Literal["box", "icosphere", "torus", "hull", "extrusion"]
    size: PositiveVec3 = Field(description="full bounding extents (x, y, z), metres")
    pos: Vec3 = (0.0, 0.0, 0.0)
    euler_deg: Vec3 = Field((0.0, 0.0, 0.0), description="extrinsic xyz Euler angles, degrees")
    material: str
    seed: int = Field(0, ge=0, description="shape randomness (hull, extrusion)")
    motion: Motion = StaticMotion()


class LightSpec(StrictModel):
    """A fixed world light (the headlight is always off: it moves with the camera and fakes events)."""

    kind: Literal["directional", "spot", "point"] = "directional"
    pos: Vec3 = (0.0, 0.0, 3.0)
    dir: Vec3 = (0.0, 0.0, -1.0)
    diffuse: Colour = (0.6, 0.6, 0.6)
    specular: Colour = (0.05, 0.05, 0.05)
    cutoff_deg: float = Field(60.0, gt=0, le=90, description="spot lights only")
    castshadow: bool | None = Field(None, description="None: follow lighting.shadows")


class LightingSpec(StrictModel):
    """World lighting: ambient term, fixed lights, shadows (off by default: they cost ~10x render time)."""

    ambient: Colour = (0.3, 0.3, 0.3)
    shadows: bool = False
    lights: list[LightSpec] = Field(default_factory=lambda: [LightSpec()], min_length=1)


class CameraSpec(StrictModel):
    """The camera rig: mono or rectified stereo with a horizontal baseline (right camera at +x)."""

    mode: Literal["mono", "stereo"] = "mono"
    width: int = Field(346, ge=16, le=4096)
    height: int = Field(260, ge=16, le=4096)
    fovy_deg: float = Field(60.0, gt=1, lt=179)
    baseline_m: float = Field(0.1, gt=0, le=2)
    msaa_samples: int = Field(
        0,
        ge=0,
        le=16,
        description="multisample anti-aliasing; > 0 smooths RGB edges but depth is then read from one "
        "sample, about 0.25 px off the pixel centre (1e-7 relative error without it): ground truth wants 0",
    )


class LookAtTrajectorySpec(StrictModel):
    """A closed smooth rig path through waypoints, looking at moving targets, with bounded motion."""

    kind: Literal["lookat"]
    positions: list[Vec3] = Field(min_length=3)
    targets: list[Vec3] = Field(min_length=3)
    roll_deg: list[float] | None = None
    max_speed: float = Field(1.0, gt=0, description="m/s")
    max_accel: float = Field(2.0, gt=0, description="m/s^2")
    max_angular_speed_deg: float = Field(90.0, gt=0, description="deg/s")
    max_angular_accel_deg: float = Field(360.0, gt=0, description="deg/s^2")

    @model_validator(mode="after")
    def _check(self) -> LookAtTrajectorySpec:
        n = len(self.positions)
        if len(self.targets) != n:
            raise ValueError(f"targets: need one per position ({n}), got {len(self.targets)}")
        if self.roll_deg is not None and len(self.roll_deg) != n:
            raise ValueError(f"roll_deg: need one per position ({n}), got {len(self.roll_deg)}")
        return self


class KeyframeTrajectorySpec(StrictModel):
    """A trajectory given as timed rig poses (OpenCV camera frame in the world, quaternion w x y z)."""

    kind: Literal["keyframes"]
    times: list[float] = Field(min_length=2, description="seconds, strictly increasing")
    positions: list[Vec3]
    quats_wxyz: list[Quat]

    @model_validator(mode="after")
    def _check(self) -> KeyframeTrajectorySpec:
        n = len(self.times)
        for name in ("positions", "quats_wxyz"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name}: need one per time ({n}), got {len(getattr(self, name))}")
        bad = [i for i in range(1, n) if self.times[i] <= self.times[i - 1]]
        if bad:
            raise ValueError(f"times: must increase strictly, but times[{bad[0]}] = {self.times[bad[0]]}")
        return self


TrajectorySpec = Annotated[LookAtTrajectorySpec | KeyframeTrajectorySpec, Field(discriminator="kind")]


class SkySpec(StrictModel):
    """A gradient skybox for outdoor scenes (at infinity: rendered depth there is the far plane)."""

    top: Colour = (0.35, 0.5, 0.8)
    bottom: Colour = (0.85, 0.88, 0.92)


class PhysicsSpec(StrictModel):
    """MuJoCo integration settings, used only when free bodies are present.

    A scene made from a user's MJCF file (``etsim render robot.xml``) takes the file's own ``<option>``
    timestep and gravity; a YAML scene sets them here (its ``mjcf`` base's are replaced).
    """

    timestep: float = Field(0.001, gt=0, le=0.01, description="seconds")
    gravity: Vec3 = (0.0, 0.0, -9.81)


class SceneSpec(StrictModel):
    """A whole scene: geometry, materials, lights, moving bodies, the camera rig and its trajectory."""

    name: str = Field(min_length=1)
    kind: Literal["room", "tabletop", "outdoor", "objects", "custom"] = "custom"
    seed: int = Field(0, ge=0, description="the seed the scene was generated or randomised from")
    mjcf: str | None = Field(None, description="a user's MJCF file (relative to the YAML) used as the base")
    camera: CameraSpec = CameraSpec()
    trajectory: TrajectorySpec
    lighting: LightingSpec = LightingSpec()
    sky: SkySpec | None = None
    textures: dict[str, TextureSpec] = Field(default_factory=dict)
    materials: dict[str, MaterialSpec] = Field(default_factory=dict)
    objects: list[ObjectSpec] = Field(default_factory=list)
    physics: PhysicsSpec = PhysicsSpec()

    @model_validator(mode="after")
    def _check_references(self) -> SceneSpec:
        for mname, mat in self.materials.items():
            if mat.texture not in self.textures:
                raise ValueError(f"materials.{mname}.texture: unknown texture {mat.texture!r}")
        seen: set[str] = set()
        for i, obj in enumerate(self.objects):
            if obj.material not in self.materials:
                raise ValueError(f"objects.{i}.material: unknown material {obj.material!r}")
            if obj.name in seen:
                raise ValueError(f"objects.{i}.name: duplicate object name {obj.name!r}")
            seen.add(obj.name)
        if not self.objects and self.mjcf is None:
            raise ValueError("objects: a scene needs objects or an mjcf base")
        return self
