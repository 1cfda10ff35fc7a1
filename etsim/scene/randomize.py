"""Domain randomisation of an existing scene from one seed: textures, lights and motion, layout kept.

Training wants many looks of one layout; ``randomize(spec, seed)`` is a pure function of both, so a
seed names one variant everywhere.
"""

from __future__ import annotations

import numpy as np

from etsim.scene.spec import LookAtTrajectorySpec, PathMotion, SceneSpec


def _jitter(rng: np.random.Generator, points: list, sigma: float) -> list:
    """Points moved by a Gaussian of ``sigma`` metres per axis."""
    moved = np.asarray(points) + rng.normal(0.0, sigma, (len(points), 3))
    return [tuple(float(v) for v in p) for p in moved]


def randomize(spec: SceneSpec, seed: int) -> SceneSpec:
    """A variant of ``spec``: new texture seeds and tints, light levels and directions, motion speeds."""
    rng = np.random.default_rng([seed, 0x5EED])
    textures = {
        name: tex.model_copy(
            update={
                "seed": int(rng.integers(2**31)),
                "contrast": float(np.clip(tex.contrast * rng.uniform(0.8, 1.2), 0.3, 1.0)),
                "tint": tuple(float(np.clip(v * rng.uniform(0.85, 1.15), 0.0, 2.0)) for v in tex.tint),
            }
        )
        for name, tex in spec.textures.items()
    }
    lights = []
    for light in spec.lighting.lights:
        level = rng.uniform(0.7, 1.3)
        d = np.asarray(light.dir) + rng.normal(0.0, 0.15, 3)
        lights.append(
            light.model_copy(
                update={
                    "diffuse": tuple(float(np.clip(v * level, 0.0, 1.0)) for v in light.diffuse),
                    "dir": tuple(float(v) for v in d / np.linalg.norm(d)),
                }
            )
        )
    lighting = spec.lighting.model_copy(update={"lights": lights})
    trajectory = spec.trajectory
    if isinstance(trajectory, LookAtTrajectorySpec):
        trajectory = trajectory.model_copy(
            update={
                "positions": _jitter(rng, trajectory.positions, 0.05),
                "targets": _jitter(rng, trajectory.targets, 0.1),
                "max_speed": trajectory.max_speed * float(rng.uniform(0.7, 1.3)),
                "max_angular_speed_deg": trajectory.max_angular_speed_deg * float(rng.uniform(0.7, 1.3)),
            }
        )
    objects = [
        obj.model_copy(
            update={
                "motion": obj.motion.model_copy(
                    update={
                        "spin_rate_deg_s": obj.motion.spin_rate_deg_s * float(rng.uniform(0.7, 1.3)),
                        "max_speed": obj.motion.max_speed * float(rng.uniform(0.7, 1.3)),
                    }
                )
            }
        )
        if isinstance(obj.motion, PathMotion)
        else obj
        for obj in spec.objects
    ]
    return SceneSpec.model_validate(
        {
            **spec.model_dump(),
            "seed": seed,
            "textures": textures,
            "lighting": lighting,
            "trajectory": trajectory,
            "objects": objects,
        }
    )
