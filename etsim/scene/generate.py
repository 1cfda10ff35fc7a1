"""The seeded scene generator: one seed gives one layout, texture set, lighting and motion.

Every generated spec is complete (it names each texture seed, mesh seed and waypoint), so the YAML
that ``etsim scene generate`` writes rebuilds the same scene with no generator involved.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np

from etsim.errors import ConfigError
from etsim.scene.spec import (
    FreeMotion,
    LightingSpec,
    LightSpec,
    LookAtTrajectorySpec,
    MaterialSpec,
    ObjectSpec,
    PathMotion,
    SceneSpec,
    SkySpec,
    TextureSpec,
)

SceneKind = Literal["room", "tabletop", "outdoor", "objects"]
_TEXTURE_KINDS = ("pink", "speckle", "checker", "blobs", "stripes", "mix")
_CLUTTER_SHAPES = ("box", "icosphere", "torus", "hull", "extrusion")


class _Builder:
    """Collects textures, materials and objects while a generator lays out a scene."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.textures: dict[str, TextureSpec] = {}
        self.materials: dict[str, MaterialSpec] = {}
        self.objects: list[ObjectSpec] = []

    def material(self, tile_m: tuple[float, float]) -> str:
        """A new random texture and material whose tile measures ``tile_m`` (low, high) metres."""
        rng = self.rng
        name = f"m{len(self.materials)}"
        tint = tuple(float(v) for v in 1.0 + rng.uniform(-0.25, 0.25, 3))
        self.textures[name] = TextureSpec(
            kind=str(rng.choice(_TEXTURE_KINDS)),
            seed=int(rng.integers(2**31)),
            size=256,
            scale=float(rng.uniform(0.6, 1.8)),
            contrast=float(rng.uniform(0.6, 0.95)),
            mean=float(rng.uniform(0.35, 0.65)),
            tint=tint,
            octaves=int(rng.integers(2, 5)),
        )
        self.materials[name] = MaterialSpec(texture=name, texture_size_m=float(rng.uniform(*tile_m)))
        return name

    def add(
        self, name: str, shape: str, size, pos, *, material: str | None = None, yaw_deg=0.0, **kw
    ) -> None:
        """Add an object (its own new material unless one is given)."""
        mat = material if material is not None else self.material((0.2, 0.8))
        self.objects.append(
            ObjectSpec(
                name=name,
                shape=shape,
                size=tuple(float(v) for v in size),
                pos=tuple(float(v) for v in pos),
                euler_deg=(0.0, 0.0, float(yaw_deg)),
                material=mat,
                seed=int(self.rng.integers(2**31)),
                **kw,
            )
        )

    def shell(self, width: float, depth: float, height: float | None) -> None:
        """Floor, and for a room four walls and a ceiling, centred on the origin."""
        t = 0.1
        self.add(
            "floor",
            "box",
            (width + 2 * t, depth + 2 * t, t),
            (0, 0, -t / 2),
            material=self.material((0.8, 2)),
        )
        if height is None:
            return
        wall = self.material((1.0, 2.5))
        self.add("wall_n", "box", (width, t, height), (0, depth / 2 + t / 2, height / 2), material=wall)
        self.add("wall_s", "box", (width, t, height), (0, -depth / 2 - t / 2, height / 2), material=wall)
        self.add("wall_e", "box", (t, depth, height), (width / 2 + t / 2, 0, height / 2), material=wall)
        self.add("wall_w", "box", (t, depth, height), (-width / 2 - t / 2, 0, height / 2), material=wall)
        self.add(
            "ceiling", "box", (width, depth, t), (0, 0, height + t / 2), material=self.material((1.0, 2.5))
        )

    def table(self, name: str, center, size, height: float) -> None:
        """A table: a top and four legs (furniture-like boxes)."""
        cx, cy = center
        sx, sy = size
        mat = self.material((0.3, 1.0))
        self.add(f"{name}_top", "box", (sx, sy, 0.04), (cx, cy, height - 0.02), material=mat)
        for i, (dx, dy) in enumerate(((-1, -1), (-1, 1), (1, -1), (1, 1))):
            pos = (cx + dx * (sx / 2 - 0.05), cy + dy * (sy / 2 - 0.05), (height - 0.04) / 2)
            self.add(f"{name}_leg{i}", "box", (0.05, 0.05, height - 0.04), pos, material=mat)

    def clutter(self, prefix: str, n: int, area, z: float, size_range=(0.06, 0.25), **kw) -> None:
        """Scatter ``n`` non-overlapping random objects at height ``z`` over ``area`` ((x0, x1), (y0, y1))."""
        placed: list[tuple[float, float, float]] = []
        for _ in range(50 * n):
            if len(placed) == n:
                break
            s = self.rng.uniform(*size_range, 3)
            r = 0.5 * float(np.hypot(s[0], s[1]))
            x, y = (
                self.rng.uniform(area[0][0] + r, area[0][1] - r),
                self.rng.uniform(area[1][0] + r, area[1][1] - r),
            )
            if all(np.hypot(x - px, y - py) > r + pr + 0.02 for px, py, pr in placed):
                placed.append((x, y, r))
                shape = str(self.rng.choice(_CLUTTER_SHAPES))
                self.add(
                    f"{prefix}{len(placed)}",
                    shape,
                    s,
                    (x, y, z + s[2] / 2),
                    yaw_deg=self.rng.uniform(0, 360),
                    **kw,
                )


def _lights(rng: np.random.Generator, n: int, height: float, spread: float) -> LightingSpec:
    """``n`` fixed directional lights from above at random tilts, plus ambient."""
    lights = []
    for _ in range(n):
        az, tilt = rng.uniform(0, 2 * np.pi), rng.uniform(0.2, 0.7)
        d = np.array([np.cos(az) * np.sin(tilt), np.sin(az) * np.sin(tilt), -np.cos(tilt)])
        pos = (-d * height)[:2] * spread
        level = float(rng.uniform(0.35, 0.6))
        lights.append(
            LightSpec(
                kind="directional",
                pos=(float(pos[0]), float(pos[1]), height),
                dir=tuple(float(v) for v in d),
                diffuse=(level, level, level),
            )
        )
    amb = float(rng.uniform(0.25, 0.4))
    return LightingSpec(ambient=(amb, amb, amb), lights=lights)


def _loop(
    rng: np.random.Generator,
    n: int,
    radius,
    height,
    target_radius,
    target_height,
    turn_deg: float,
    center=(0.0, 0.0),
) -> tuple[list, list]:
    """Waypoints on a jittered ellipse and look-at targets ``turn_deg`` (+-30) ahead of outward radial."""
    phase = rng.uniform(0, 2 * np.pi)
    angles = phase + np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.2, 0.2, n)
    positions, targets = [], []
    for a in angles:
        r = rng.uniform(0.85, 1.15)
        positions.append(
            (
                center[0] + radius[0] * r * np.cos(a),
                center[1] + radius[1] * r * np.sin(a),
                rng.uniform(*height),
            )
        )
        b = a + np.radians(turn_deg + rng.uniform(-30, 30))
        targets.append(
            (
                center[0] + target_radius[0] * np.cos(b),
                center[1] + target_radius[1] * np.sin(b),
                rng.uniform(*target_height),
            )
        )
    as_float = lambda pts: [tuple(float(v) for v in p) for p in pts]  # noqa: E731
    return as_float(positions), as_float(targets)


def _room(rng: np.random.Generator, b: _Builder) -> dict:
    w, d, h = rng.uniform(5, 7), rng.uniform(4.5, 6), rng.uniform(2.6, 3.0)
    b.shell(w, d, h)
    for i in range(int(rng.integers(2, 4))):  # desks along the north and south walls, with things on them
        side = 1 if i % 2 == 0 else -1
        x = rng.uniform(-w / 2 + 1.0, w / 2 - 1.0)
        y = side * (d / 2 - 0.45)
        b.table(f"desk{i}", (x, y), (1.4, 0.7), 0.75)
        b.clutter(f"desk{i}_item", int(rng.integers(2, 5)), ((x - 0.65, x + 0.65), (y - 0.3, y + 0.3)), 0.75)
    for i in range(int(rng.integers(2, 4))):  # cabinets and shelves against the east and west walls
        side = 1 if i % 2 == 0 else -1
        sx, sy, sz = rng.uniform(0.4, 0.6), rng.uniform(0.8, 1.4), rng.uniform(0.9, 2.0)
        y = rng.uniform(-d / 2 + 0.8, d / 2 - 0.8)
        b.add(
            f"cabinet{i}",
            "box",
            (sx, sy, sz),
            (side * (w / 2 - sx / 2), y, sz / 2),
            material=b.material((0.3, 1.0)),
        )
    b.clutter(
        "floor_item",
        int(rng.integers(3, 6)),
        ((-w / 2 + 0.8, w / 2 - 0.8), (-d / 2 + 0.8, d / 2 - 0.8)),
        0.0,
        size_range=(0.15, 0.4),
    )
    positions, targets = _loop(rng, 7, (0.16 * w, 0.16 * d), (1.2, 1.7), (0.5 * w, 0.5 * d), (0.4, 1.6), 20.0)
    return {
        "positions": positions,
        "targets": targets,
        "max_speed": 0.8,
        "max_angular_speed_deg": 60.0,
        "lighting": _lights(rng, 2, h - 0.1, 0.3),
    }


def _tabletop(rng: np.random.Generator, b: _Builder) -> dict:
    b.shell(6.0, 6.0, 3.0)
    b.table("table", (0.0, 0.0), (1.6, 1.0), 0.75)
    b.clutter("item", int(rng.integers(8, 15)), ((-0.78, 0.78), (-0.48, 0.48)), 0.75, size_range=(0.06, 0.25))
    positions, targets = _loop(rng, 6, (1.6, 1.4), (1.3, 1.6), (0.4, 0.25), (0.75, 0.9), 180.0)
    return {
        "positions": positions,
        "targets": targets,
        "max_speed": 0.6,
        "max_angular_speed_deg": 60.0,
        "lighting": _lights(rng, 2, 2.9, 0.3),
    }


def _outdoor(rng: np.random.Generator, b: _Builder) -> dict:
    b.shell(40.0, 40.0, None)
    fence = b.material((0.5, 1.5))
    for i, a in enumerate(np.linspace(0, 2 * np.pi, 24, endpoint=False)):  # a fence ring, 11 m out
        b.add(
            f"fence{i}",
            "box",
            (2.8, 0.08, 1.2),
            (11 * np.cos(a), 11 * np.sin(a), 0.6),
            material=fence,
            yaw_deg=float(np.degrees(a)) + 90,
        )
    for i in range(int(rng.integers(6, 11))):  # trees: trunk and canopy
        r, a = rng.uniform(6.5, 10), rng.uniform(0, 2 * np.pi)
        x, y, th = r * np.cos(a), r * np.sin(a), rng.uniform(1.5, 3)
        b.add(
            f"tree{i}_trunk", "extrusion", (0.35, 0.35, th), (x, y, th / 2), material=b.material((0.3, 0.8))
        )
        c = rng.uniform(1.5, 2.8)
        b.add(
            f"tree{i}_canopy",
            "icosphere",
            (c, c, c * 0.9),
            (x, y, th + c * 0.35),
            material=b.material((0.5, 1.5)),
        )
    for i in range(int(rng.integers(2, 4))):  # sheds
        r, a = rng.uniform(7, 9.5), rng.uniform(0, 2 * np.pi)
        s = rng.uniform(1.5, 3.0, 3) * (1, 1, 0.9)
        b.add(
            f"shed{i}",
            "box",
            s,
            (r * np.cos(a), r * np.sin(a), s[2] / 2),
            material=b.material((0.5, 1.5)),
            yaw_deg=rng.uniform(0, 90),
        )
    b.clutter("rock", int(rng.integers(10, 16)), ((-9, 9), (-9, 9)), 0.0, size_range=(0.3, 0.9))
    b.objects[:] = [o for o in b.objects if not (o.name.startswith("rock") and np.hypot(*o.pos[:2]) < 6.2)]
    positions, targets = _loop(rng, 8, (4.5, 4.0), (1.4, 2.0), (10.0, 10.0), (0.5, 2.5), 30.0)
    return {
        "positions": positions,
        "targets": targets,
        "max_speed": 1.5,
        "max_angular_speed_deg": 60.0,
        "lighting": _lights(rng, 2, 10.0, 1.0),
        "sky": SkySpec(),
    }


def _objects(rng: np.random.Generator, b: _Builder) -> dict:
    b.shell(6.0, 6.0, 3.0)
    for i in range(int(rng.integers(4, 7))):  # mocap bodies on closed paths in the middle of the room
        c = rng.uniform(-1.0, 1.0, 2)
        pts = [
            (float(c[0] + dx), float(c[1] + dy), float(z))
            for dx, dy, z in zip(
                rng.uniform(-0.6, 0.6, 4), rng.uniform(-0.6, 0.6, 4), rng.uniform(0.4, 1.6, 4), strict=True
            )
        ]
        motion = PathMotion(
            kind="path",
            waypoints=pts,
            spin_axis=tuple(float(v) for v in rng.normal(size=3)),
            spin_rate_deg_s=float(rng.uniform(20, 90)),
            max_speed=float(rng.uniform(0.3, 0.8)),
            max_accel=1.5,
        )
        s = rng.uniform(0.2, 0.45, 3)
        b.add(f"mover{i}", str(rng.choice(_CLUTTER_SHAPES)), s, pts[0], motion=motion)
    for i in range(int(rng.integers(2, 4))):  # free bodies thrown onto the floor
        v = (*rng.uniform(-0.8, 0.8, 2), rng.uniform(0, 1.5))
        motion = FreeMotion(
            kind="free",
            linear_velocity=tuple(float(x) for x in v),
            angular_velocity_deg_s=tuple(float(x) for x in rng.uniform(-180, 180, 3)),
        )
        s = rng.uniform(0.15, 0.3, 3)
        b.add(
            f"thrown{i}",
            str(rng.choice(("box", "hull", "icosphere"))),
            s,
            (*rng.uniform(-1.2, 1.2, 2), rng.uniform(1.0, 1.8)),
            motion=motion,
        )
    b.clutter("floor_item", int(rng.integers(3, 6)), ((-2.4, 2.4), (-2.4, 2.4)), 0.0, size_range=(0.15, 0.4))
    positions, targets = _loop(rng, 5, (2.3, 2.3), (1.4, 1.8), (0.3, 0.3), (0.6, 1.0), 180.0)
    return {
        "positions": positions,
        "targets": targets,
        "max_speed": 0.4,
        "max_angular_speed_deg": 45.0,
        "lighting": _lights(rng, 2, 2.9, 0.3),
    }


_GENERATORS: dict[str, Callable[[np.random.Generator, _Builder], dict]] = {
    "room": _room,
    "tabletop": _tabletop,
    "outdoor": _outdoor,
    "objects": _objects,
}


def generate_scene(seed: int, kind: SceneKind = "room", name: str | None = None) -> SceneSpec:
    """A complete procedural scene of ``kind`` from ``seed`` (same seed, same spec)."""
    if kind not in _GENERATORS:
        raise ConfigError(f"kind: unknown scene kind {kind!r}; choose one of {', '.join(_GENERATORS)}")
    if seed < 0:
        raise ConfigError(f"seed: must be >= 0, got {seed}")
    rng = np.random.default_rng(seed)
    b = _Builder(rng)
    out = _GENERATORS[kind](rng, b)
    trajectory = LookAtTrajectorySpec(
        kind="lookat",
        positions=out["positions"],
        targets=out["targets"],
        max_speed=out["max_speed"],
        max_angular_speed_deg=out["max_angular_speed_deg"],
    )
    return SceneSpec(
        name=name or f"{kind}_{seed}",
        kind=kind,
        seed=seed,
        trajectory=trajectory,
        lighting=out["lighting"],
        sky=out.get("sky"),
        textures=b.textures,
        materials=b.materials,
        objects=b.objects,
    )
