"""Scenes: the validated spec, the seeded generator, and the builder that makes a MuJoCo model of them."""

from etsim.scene.build import BuiltScene, build_scene
from etsim.scene.spec import SceneSpec

__all__ = ["BuiltScene", "SceneSpec", "build_scene"]
