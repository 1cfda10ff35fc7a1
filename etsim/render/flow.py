"""Image-plane motion field from depth, segmentation and known velocities, to pace adaptive rendering.

The event simulator interpolates log intensity linearly between render ticks, so the renderer picks the
next tick such that no pixel moves more than a bound in between: ``dt = bound / max ||flow||`` (ESIM's
adaptive sampling). The flow here is the exact motion field of the rendered geometry at one instant,
computed from the camera's and the bodies' twists (no optical-flow estimation).

For a camera-frame point ``P = Z (x, y, 1)`` moving as ``dP = a + ω × P`` (``a``, ``ω``: the relative
linear and angular velocity of its body, in the camera frame), the flow in pixels per second is
``u̇ = fx ((a_x - x a_z) / Z + ω_y (1 + x²) - ω_z y - ω_x x y)`` and
``v̇ = fy ((a_y - y a_z) / Z - ω_x (1 + y²) + ω_z x + ω_y x y)``.
Pixels that see no geom (or the far plane) are points at infinity: ``1/Z = 0``, camera rotation only.
"""

from __future__ import annotations

import mujoco
import numpy as np

from etsim.errors import ConfigError, EtsimError
from etsim.render.frame import CameraView, Frame
from etsim.scene.build import FAR_M
from etsim.sim import SceneSim

#: Depth at or beyond this (metres) is the far plane: nothing was hit there.
FAR_DEPTH_M = FAR_M * (1.0 - 1e-3)

#: A moving body's ``(origin position (3,), origin velocity (3,), angular velocity (3,))``, world frame.
BodyTwist = tuple[np.ndarray, np.ndarray, np.ndarray]


def _rig_camera_twists(sim: SceneSim) -> list[tuple[np.ndarray, np.ndarray]]:
    """World-frame ``(v, w)`` of every rig camera's optical centre, from one evaluation of the rig twist."""
    v, w = sim.rig_trajectory.twist(sim.time)
    c0 = sim.camera_pose(0)[:3, 3]
    offsets = [sim.camera_pose(i)[:3, 3] - c0 for i in range(len(sim.scene.camera_ids))]
    return [(v + np.cross(w, r), w) for r in offsets]


def camera_twist(sim: SceneSim, index: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """World-frame velocity (3,) m/s of rig camera ``index``'s optical centre and its angular velocity (3,).

    The rig frame is the left camera's, so a camera at offset ``r`` from it moves at ``v + w × r``.
    """
    return _rig_camera_twists(sim)[index]


def body_twists(sim: SceneSim) -> dict[int, BodyTwist]:
    """Origin position, origin velocity and angular velocity (world frame) of every moving body, by id.

    Mocap bodies on paths take their trajectory's twist (MuJoCo reports zero velocity for mocap bodies).
    Bodies with degrees of freedom take MuJoCo's: ``SceneSim`` updates only the kinematics when it settles,
    which leaves ``subtree_com``, ``cdof`` and ``cvel`` from before the last step, so this first runs
    ``mj_comPos`` and ``mj_comVel`` on ``sim.data`` (they write only those derived quantities, which the
    next ``mj_step`` recomputes anyway). ``mjOBJ_XBODY`` gives the velocity at the body frame origin
    (``xpos``); ``mjOBJ_BODY`` would give it at the body's centre of mass (``xipos``).
    """
    model, data = sim.model, sim.data
    out: dict[int, BodyTwist] = {}
    for body in sim.scene.moving:
        v, w = body.trajectory.twist(sim.time)
        body_id = int(model.body(body.name).id)
        out[body_id] = (data.xpos[body_id].copy(), v, w)
    if model.nv == 0:
        return out
    mujoco.mj_comPos(model, data)
    mujoco.mj_comVel(model, data)
    res = np.empty(6)
    for body_id in range(1, model.nbody):
        if model.body_dofnum[model.body_weldid[body_id]] == 0:
            continue  # welded to the world or to a mocap body
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, body_id, res, 0)
        out[body_id] = (data.xpos[body_id].copy(), res[3:].copy(), res[:3].copy())
    return out


def _flow_planes(
    view: CameraView, cam_twist: tuple[np.ndarray, np.ndarray], bodies: dict[int, BodyTwist], stride: int
) -> np.ndarray:
    """The motion field as (2, Hs, Ws) float32 planes ``(u̇, v̇)``: see :func:`image_flow`."""
    K = view.K
    fx, fy, cx, cy = (float(k) for k in (K[0, 0], K[1, 1], K[0, 2], K[1, 2]))
    H, W = view.depth.shape
    z = view.depth[::stride, ::stride]
    x = ((np.arange(0, W, stride) - cx) / fx).astype(np.float32)[None, :]  # normalised image coordinates
    y = ((np.arange(0, H, stride) - cy) / fy).astype(np.float32)[:, None]
    inv_z = np.zeros(z.shape, np.float32)
    np.divide(np.float32(1.0), z, out=inv_z, where=z < FAR_DEPTH_M)  # NaN, far plane: 0, at infinity

    # per label, the relative motion dP = a + ω × P in the camera frame; label 0 is the static world
    seen = bodies if view.body_id is not None else {}
    twists = np.zeros((1 + len(seen), 3, 3))  # per label: origin, velocity, angular velocity (world)
    for i, tw in enumerate(seen.values(), start=1):
        twists[i] = tw
    o_b, v_b, w_b = twists[:, 0], twists[:, 1], twists[:, 2]
    R_wc, c = view.T_wc[:3, :3], view.T_wc[:3, 3]
    v_cam, w_cam = cam_twist
    a = (v_b + np.cross(w_b, c - o_b) - v_cam) @ R_wc  # rows times R_wc: R_cw applied to each
    omega = (w_b - w_cam) @ R_wc
    table = np.concatenate([a, omega], axis=1).T.astype(np.float32)  # (6, labels)
    if not seen:
        ax, ay, az, ox, oy, oz = table[:, 0]
    else:
        lut = np.zeros(max(seen) + 2, dtype=np.intp)  # last entry 0: ids past the table (and -1) are static
        lut[list(seen)] = np.arange(1, len(seen) + 1)
        label = np.take(lut, view.body_id[::stride, ::stride], mode="clip")
        ax, ay, az, ox, oy, oz = (np.take(coef, label) for coef in table)

    xy = x * y
    flow = np.empty((2, *z.shape), np.float32)
    flow[0] = fx * ((ax - x * az) * inv_z + oy * (1.0 + x * x) - oz * y - ox * xy)
    flow[1] = fy * ((ay - y * az) * inv_z - ox * (1.0 + y * y) + oz * x + oy * xy)
    return flow


def image_flow(
    view: CameraView,
    cam_twist: tuple[np.ndarray, np.ndarray],
    bodies: dict[int, BodyTwist],
    stride: int = 1,
) -> np.ndarray:
    """Motion field (Hs, Ws, 2) float32 px/s at pixels ``[::stride, ::stride]`` of ``view``, from twists.

    ``cam_twist`` is the camera's world-frame ``(v, w)`` (:func:`camera_twist`), ``bodies`` the moving
    bodies (:func:`body_twists`); a pixel whose ``body_id`` is not among them is static, and so is every
    pixel when the view has no segmentation (``body_id`` None).
    """
    return np.moveaxis(_flow_planes(view, cam_twist, bodies, stride), 0, -1)


def max_image_speed(frame: Frame, sim: SceneSim, stride: int = 2) -> float:
    """Largest image speed (px/s) over every view of ``frame``, rendered from ``sim`` at its current time.

    ``stride`` subsamples the pixels; the motion field is smooth within a surface, so the maximum found
    is close to the true one.
    """
    if sim.time != frame.t:
        raise EtsimError(f"frame is from t={frame.t} s but the sim is at t={sim.time} s: velocities differ")
    bodies = body_twists(sim)
    speed2 = 0.0
    for view, cam in zip(frame.views, _rig_camera_twists(sim), strict=True):
        u, v = _flow_planes(view, cam, bodies, stride)
        speed2 = max(speed2, float(np.max(u * u + v * v)))
    return float(np.sqrt(speed2))


def next_render_time(
    t: float,
    speed_px_s: float,
    *,
    bound_px: float = 0.5,
    min_dt: float,
    max_dt: float,
    t_stop: float,
) -> float:
    """Next render time ``t + clamp(bound_px / speed, min_dt, max_dt)``, cut to ``t_stop`` exactly.

    ``t_stop`` is a boundary (a tracking step) the caller must render at; speed 0 gives ``max_dt``. A
    step that would leave less than ``min_dt`` before ``t_stop`` goes to ``t_stop`` instead.
    """
    if not (np.isfinite(min_dt) and min_dt > 0 and np.isfinite(max_dt) and max_dt >= min_dt):
        raise ConfigError(f"min_dt, max_dt: need 0 < min_dt <= max_dt, finite, got {min_dt}, {max_dt}")
    if not (np.isfinite(bound_px) and bound_px > 0):
        raise ConfigError(f"bound_px: must be a positive number of pixels, got {bound_px}")
    if not speed_px_s >= 0:
        raise ConfigError(f"speed_px_s: must be >= 0, got {speed_px_s}")
    if not t_stop > t:
        raise EtsimError(f"t_stop={t_stop} s must be after t={t} s")
    dt = max_dt if speed_px_s == 0 else float(np.clip(bound_px / speed_px_s, min_dt, max_dt))
    if t_stop - (t + dt) < min_dt:  # no sliver of a step before t_stop (float sums land just short of it)
        return t_stop
    return t + dt
