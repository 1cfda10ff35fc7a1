"""Turn a :class:`SceneSpec` into a compiled MuJoCo model with its camera rig and moving bodies.

The rig is a mocap body whose frame *is* the left camera's OpenCV frame (x right, y down, z forward),
so the rig pose is ``T_wc`` of the left camera; the right camera sits at ``+baseline`` along its x.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from etsim.errors import ConfigError
from etsim.geometry import intrinsics_from_fovy, matrix_to_quat_wxyz
from etsim.scene.meshes import SMOOTH_SHAPES, make_mesh, mujoco_mesh_arrays
from etsim.scene.spec import (
    FreeMotion,
    LookAtTrajectorySpec,
    ObjectSpec,
    PathMotion,
    SceneSpec,
    TrajectorySpec,
)
from etsim.scene.textures import make_texture
from etsim.scene.trajectory import (
    KeyframeTrajectory,
    LookAtTrajectory,
    SpinPathTrajectory,
    Trajectory,
)

RIG_BODY = "etsim_rig"
CAMERA_NAMES = ("etsim_cam_left", "etsim_cam_right")
#: MuJoCo camera (looks along -z, y up) expressed in the rig's OpenCV frame: 180 degrees about x.
_CAM_IN_RIG_QUAT = (0.0, 1.0, 0.0, 0.0)
#: Near and far clip planes, metres: near enough for a close table top, far past the 50 m depth cap.
NEAR_M, FAR_M = 0.02, 200.0
_LIGHT_TYPES = {
    "directional": mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
    "spot": mujoco.mjtLightType.mjLIGHT_SPOT,
    "point": mujoco.mjtLightType.mjLIGHT_POINT,
}


@dataclass(frozen=True)
class MovingBody:
    """A mocap body and the trajectory that drives it."""

    name: str
    mocap_id: int
    trajectory: Trajectory


@dataclass(frozen=True)
class BuiltScene:
    """A compiled scene: the model plus what the simulator and renderer need to know about it."""

    spec: SceneSpec
    model: mujoco.MjModel
    rig_mocap_id: int
    camera_ids: tuple[int, ...]  # left, then right for stereo
    trajectory: Trajectory  # the rig's, T_wc of the left camera
    moving: tuple[MovingBody, ...]
    has_free_bodies: bool  # degrees of freedom to integrate (free objects or the user's MJCF)
    K: np.ndarray  # (3, 3)
    width: int
    height: int

    @property
    def stereo(self) -> bool:
        """Whether the rig carries a right camera."""
        return len(self.camera_ids) == 2

    @property
    def baseline(self) -> float:
        """Stereo baseline in metres."""
        return self.spec.camera.baseline_m


def make_trajectory(spec: TrajectorySpec) -> Trajectory:
    """Build the rig trajectory a trajectory spec describes."""
    if isinstance(spec, LookAtTrajectorySpec):
        n = len(spec.positions)
        roll = np.radians(spec.roll_deg) if spec.roll_deg is not None else np.zeros(n)
        return LookAtTrajectory(
            np.asarray(spec.positions),
            np.asarray(spec.targets),
            roll,
            max_speed=spec.max_speed,
            max_accel=spec.max_accel,
            max_angular_speed=np.radians(spec.max_angular_speed_deg),
            max_angular_accel=np.radians(spec.max_angular_accel_deg),
        )
    return KeyframeTrajectory(np.asarray(spec.times), np.asarray(spec.positions), np.asarray(spec.quats_wxyz))


def _object_quat(obj: ObjectSpec) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternion of an object's extrinsic xyz Euler angles."""
    return matrix_to_quat_wxyz(Rotation.from_euler("xyz", obj.euler_deg, degrees=True).as_matrix())


def _add_materials(mj: mujoco.MjSpec, scene: SceneSpec) -> None:
    """Add every texture (generated from its own seed) and material of the scene."""
    for name, tex in scene.textures.items():
        pixels = make_texture(
            tex.kind,
            np.random.default_rng(tex.seed),
            tex.size,
            scale=tex.scale,
            contrast=tex.contrast,
            mean=tex.mean,
            tint=tex.tint,
            octaves=tex.octaves,
        )
        t = mj.add_texture(
            name=f"tex_{name}",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            width=tex.size,
            height=tex.size,
            nchannel=3,
        )
        t.data = pixels.tobytes()
    for name, mat in scene.materials.items():
        m = mj.add_material(
            name=f"mat_{name}", specular=mat.specular, shininess=mat.shininess, reflectance=0.0
        )
        m.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = f"tex_{mat.texture}"
    if scene.sky is not None:
        mj.add_texture(
            name="tex_sky",
            type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
            builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
            rgb1=scene.sky.top,
            rgb2=scene.sky.bottom,
            width=256,
            height=256,
        )


def _add_object(mj: mujoco.MjSpec, scene: SceneSpec, obj: ObjectSpec) -> None:
    """Add one object as its own body: static, mocap (moved along its path) or free."""
    mesh = make_mesh(obj.shape, np.random.default_rng(obj.seed), obj.size)
    mat = scene.materials[obj.material]
    arrays = mujoco_mesh_arrays(mesh, mat.texture_size_m, smooth=obj.shape in SMOOTH_SHAPES)
    mesh_spec = mj.add_mesh(name=f"mesh_{obj.name}", **arrays)
    quat = _object_quat(obj)
    motion = obj.motion
    body = mj.worldbody.add_body(name=obj.name, pos=obj.pos, quat=quat, mocap=isinstance(motion, PathMotion))
    geom = body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"mesh_{obj.name}", material=f"mat_{obj.material}"
    )
    if isinstance(motion, FreeMotion):
        mesh_spec.inertia = (
            mujoco.mjtMeshInertia.mjMESH_INERTIA_EXACT
        )  # not the convex hull's (tori, extrusions)
        body.add_freejoint()
        geom.density = motion.density
        return
    body.explicitinertial = (
        True  # never simulated: no mesh-volume inertia (thin meshes would fail to compile)
    )
    body.mass = 1.0
    body.inertia = (1.0, 1.0, 1.0)


def _object_path(obj: ObjectSpec) -> SpinPathTrajectory | None:
    """The path of an object that moves on one (``PathMotion``), else None; errors name the object."""
    motion = obj.motion
    if not isinstance(motion, PathMotion):
        return None
    try:
        return SpinPathTrajectory(
            np.asarray(motion.waypoints),
            axis=np.asarray(motion.spin_axis),
            spin_rate=np.radians(motion.spin_rate_deg_s),
            initial_quat_wxyz=_object_quat(obj),
            max_speed=motion.max_speed,
            max_accel=motion.max_accel,
        )
    except ConfigError as err:
        raise ConfigError(f"objects[{obj.name!r}].motion: {err}") from None


def check_paths(scene: SceneSpec) -> tuple[Trajectory, dict[str, SpinPathTrajectory]]:
    """The rig's trajectory and the paths of the objects that move on one, by name.

    The field checks of the spec cannot see a path's geometry (coincident waypoints, a target on the
    camera, a look direction along ``up``); building the paths finds it, and the error names the field.
    """
    paths = {obj.name: path for obj in scene.objects if (path := _object_path(obj)) is not None}
    try:
        return make_trajectory(scene.trajectory), paths
    except ConfigError as err:
        raise ConfigError(f"trajectory: {err}") from None


def _add_lights(mj: mujoco.MjSpec, scene: SceneSpec) -> None:
    """Fixed world lights; the ambient term is shared among them; the headlight is switched off."""
    mj.visual.headlight.active = 0
    mj.visual.headlight.ambient = (0.0, 0.0, 0.0)
    mj.visual.headlight.diffuse = (0.0, 0.0, 0.0)
    mj.visual.headlight.specular = (0.0, 0.0, 0.0)
    lights = scene.lighting.lights
    ambient = np.asarray(scene.lighting.ambient) / len(lights)
    for i, light in enumerate(lights):
        shadow = scene.lighting.shadows if light.castshadow is None else light.castshadow
        mj.worldbody.add_light(
            name=f"etsim_light{i}",
            type=_LIGHT_TYPES[light.kind],
            pos=light.pos,
            dir=light.dir,
            diffuse=light.diffuse,
            specular=light.specular,
            ambient=ambient,
            cutoff=light.cutoff_deg,
            castshadow=shadow,
        )


def _add_rig(mj: mujoco.MjSpec, scene: SceneSpec) -> None:
    """The mocap camera rig: left camera at its origin, right camera at +baseline along x (stereo)."""
    cam = scene.camera
    rig = mj.worldbody.add_body(name=RIG_BODY, mocap=True)
    n_cams = 2 if cam.mode == "stereo" else 1
    for i in range(n_cams):
        rig.add_camera(
            name=CAMERA_NAMES[i],
            pos=(cam.baseline_m * i, 0.0, 0.0),
            quat=_CAM_IN_RIG_QUAT,
            fovy=cam.fovy_deg,
        )
    vis = mj.visual
    vis.global_.offwidth = max(vis.global_.offwidth, cam.width)
    vis.global_.offheight = max(vis.global_.offheight, cam.height)
    vis.quality.offsamples = cam.msaa_samples


def _base_spec(scene: SceneSpec) -> mujoco.MjSpec:
    """An empty spec, or the user's MJCF file that the scene names."""
    if scene.mjcf is None:
        mj = mujoco.MjSpec()
        mj.modelname = scene.name
        return mj
    path = Path(scene.mjcf)
    if not path.is_file():
        raise ConfigError(f"scene {scene.name!r}: mjcf: no such file {path}")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as err:  # MuJoCo raises ValueError with the parser's message
        raise ConfigError(f"{path}: MuJoCo could not load this MJCF: {err}") from err


def build_scene(scene: SceneSpec) -> BuiltScene:
    """Compile ``scene`` into a model with its rig, lights and moving bodies."""
    try:
        trajectory, paths = check_paths(scene)
    except ConfigError as err:
        raise ConfigError(f"scene {scene.name!r}: {err}") from None
    mj = _base_spec(scene)
    mj.option.timestep = scene.physics.timestep
    mj.option.gravity = scene.physics.gravity
    _add_materials(mj, scene)
    _add_lights(mj, scene)
    for obj in scene.objects:
        _add_object(mj, scene, obj)
    _add_rig(mj, scene)
    try:
        model = mj.compile()
    except Exception as err:
        raise ConfigError(f"scene {scene.name!r}: MuJoCo could not compile it: {err}") from err
    extent = model.stat.extent
    model.vis.map.znear = NEAR_M / extent
    model.vis.map.zfar = FAR_M / extent
    moving_bodies = tuple(
        MovingBody(name, int(model.body(name).mocapid[0]), traj) for name, traj in paths.items()
    )
    cam_ids = tuple(
        model.camera(CAMERA_NAMES[i]).id for i in range(2 if scene.camera.mode == "stereo" else 1)
    )
    cam = scene.camera
    return BuiltScene(
        spec=scene,
        model=model,
        rig_mocap_id=int(model.body(RIG_BODY).mocapid[0]),
        camera_ids=cam_ids,
        trajectory=trajectory,
        moving=moving_bodies,
        has_free_bodies=model.nv > 0,
        K=intrinsics_from_fovy(cam.fovy_deg, cam.width, cam.height),
        width=cam.width,
        height=cam.height,
    )
