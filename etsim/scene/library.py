"""Find a scene by what a user types: a bundled name, a YAML spec, or their own MJCF file."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from etsim.config import load_yaml_model
from etsim.errors import ConfigError
from etsim.resources import data_dir
from etsim.scene.build import check_paths
from etsim.scene.spec import LookAtTrajectorySpec, PhysicsSpec, SceneSpec

DEFAULT_SCENE = "office"


def bundled_scenes() -> list[str]:
    """Names of the scenes shipped in ``scenes/``."""
    return sorted(p.stem for p in data_dir("scenes").glob("*.yaml"))


def load_scene_file(path: str | Path) -> SceneSpec:
    """Load a scene YAML; an ``mjcf`` path in it is taken relative to the YAML's folder."""
    path = Path(path)
    spec = load_yaml_model(SceneSpec, path)
    try:
        check_paths(spec)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    if spec.mjcf is not None and not Path(spec.mjcf).is_absolute():
        spec = spec.model_copy(update={"mjcf": str((path.parent / spec.mjcf).resolve())})
    return spec


def scene_from_mjcf(path: str | Path) -> SceneSpec:
    """A scene around a user's MJCF model: default lights, the rig orbiting the model's centre."""
    path = Path(path).resolve()
    if not path.is_file():
        raise ConfigError(f"{path}: no such MJCF file")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as err:
        raise ConfigError(f"{path}: MuJoCo could not load this MJCF: {err}") from err
    if model.ngeom == 0:
        raise ConfigError(f"{path}: the model has no geoms: nothing for the camera to see")
    center, extent = _extent(model)
    radius = max(1.2, 1.5 * extent)
    angles = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    positions = [(center + [radius * np.cos(a), radius * np.sin(a), 0.4 * radius]).tolist() for a in angles]
    targets = [
        (center + [0.1 * extent * np.cos(2 * a), 0.1 * extent * np.sin(2 * a), 0.0]).tolist() for a in angles
    ]
    trajectory = LookAtTrajectorySpec(kind="lookat", positions=positions, targets=targets)
    physics = PhysicsSpec(timestep=model.opt.timestep, gravity=tuple(model.opt.gravity.tolist()))
    return SceneSpec(name=path.stem, kind="custom", mjcf=str(path), trajectory=trajectory, physics=physics)


def _extent(model: mujoco.MjModel) -> tuple[np.ndarray, float]:
    """Centre and radius of the model's bounding sphere at rest, its planes left out.

    MuJoCo's ``stat.extent`` counts a floor plane's size, so a model on a 50 m floor would be seen from
    75 m, a dot; a plane is infinite to the renderer anyway. A model of planes alone keeps MuJoCo's.
    """
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    solid = model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE
    if not solid.any():
        return np.asarray(model.stat.center), float(model.stat.extent)
    pos, r = data.geom_xpos[solid], model.geom_rbound[solid][:, None]
    lo, hi = (pos - r).min(axis=0), (pos + r).max(axis=0)
    return (lo + hi) / 2, float(np.linalg.norm(hi - lo) / 2)


def resolve_scene(ref: str | Path) -> SceneSpec:
    """The scene ``ref`` names: a ``.yaml`` spec, an ``.xml`` MJCF file, or a bundled scene's name."""
    path = Path(ref)
    if path.suffix in (".yaml", ".yml"):
        return load_scene_file(path)
    if path.suffix == ".xml":
        return scene_from_mjcf(path)
    bundled = data_dir("scenes") / f"{ref}.yaml"
    if bundled.is_file():
        return load_scene_file(bundled)
    raise ConfigError(
        f"scene {str(ref)!r}: not a .yaml or .xml file and not a bundled scene "
        f"(bundled: {', '.join(bundled_scenes()) or 'none'})"
    )
