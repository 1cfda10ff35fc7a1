"""The analytic motion field against finite differences of projection over a short sim step."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import keyframe_scene

from etsim.errors import ConfigError, EtsimError
from etsim.geometry import backproject, invert_pose, make_pose, project, transform_points
from etsim.render import FrameStream
from etsim.render.flow import (
    FAR_DEPTH_M,
    body_twists,
    camera_twist,
    image_flow,
    max_image_speed,
    next_render_time,
)
from etsim.scene import build_scene
from etsim.scene.spec import SceneSpec

#: Rig keyframes at t = 0 and 1 s: translates about 0.6 m and turns; looks up enough to see the sky.
MOVING_RIG = [((-0.4, -1.2, 1.1), (0.2, 1.5, 1.6)), ((0.2, -0.8, 1.3), (-0.4, 1.4, 1.2))]
PATH_BOX = {
    "name": "mover",
    "shape": "box",
    "size": (0.3, 0.25, 0.2),
    "pos": (0.0, 0.8, 0.9),
    "material": "m",
    "motion": {
        "kind": "path",
        "waypoints": [(0.0, 0.8, 0.9), (0.4, 1.0, 1.1), (-0.3, 1.1, 1.0)],
        "spin_axis": (0.3, 1.0, 0.2),
        "spin_rate_deg_s": 120.0,
        "max_speed": 1.5,
        "max_accel": 3.0,
    },
}
FREE_CUBE = {
    "name": "thrown",
    "shape": "box",
    "size": (0.3, 0.3, 0.3),
    "pos": (0.0, 0.8, 1.0),
    "euler_deg": (10.0, 20.0, 30.0),
    "material": "m",
    "motion": {"kind": "free", "linear_velocity": (1.0, -0.5, 0.8), "angular_velocity_deg_s": (200, -90, 60)},
}


def _with_physics(spec: SceneSpec, **physics: object) -> SceneSpec:
    data = spec.model_dump()
    data["physics"].update(physics)
    return SceneSpec.model_validate(data)


def _body_poses(sim) -> np.ndarray:
    """``T_wb`` (nbody, 4, 4) of every body from MuJoCo's kinematics."""
    return np.stack(
        [make_pose(R.reshape(3, 3), p) for R, p in zip(sim.data.xmat, sim.data.xpos, strict=True)]
    )


def _flow_and_truth(spec: SceneSpec, t: float, h: float, index: int) -> tuple[np.ndarray, ...]:
    """Analytic flow at t, finite-difference flow over [t, t + h] (N, 2) each, body id (N,), static flow."""
    with FrameStream(build_scene(spec), segmentation=True) as stream:
        sim = stream.sim
        view = stream.render_at(t).views[index]
        cam = camera_twist(sim, index)
        flow = image_flow(view, cam, body_twists(sim)).reshape(-1, 2)
        static = image_flow(view, cam, {}).reshape(-1, 2)
        T_wb0, T_wc0, t0 = _body_poses(sim), view.T_wc, sim.data.time
        sim.advance_to(t + h)
        T_wb1, T_wc1 = _body_poses(sim), sim.camera_pose(index)
        if stream.scene.has_free_bodies:  # free bodies must have moved by exactly h
            assert sim.data.time - t0 == pytest.approx(h, abs=1e-9)
    H, W = view.depth.shape
    v, u = np.mgrid[0:H, 0:W]
    uv = np.stack([u.ravel(), v.ravel()], 1).astype(float)
    z = view.depth.ravel().astype(float)
    body = view.body_id.ravel()
    near = (body >= 0) & (z < FAR_DEPTH_M)
    K = view.K
    # surface points ride on their body; sky pixels are directions, moved by the camera rotation only
    X0 = transform_points(T_wc0, backproject(K, uv[near], z[near]))
    T_rel = T_wb1[body[near]] @ invert_pose(T_wb0[body[near]])
    X1 = np.einsum("nij,nj->ni", T_rel[:, :3, :3], X0) + T_rel[:, :3, 3]
    d_w = backproject(K, uv[~near], np.ones((~near).sum())) @ T_wc0[:3, :3].T
    P0, P1 = np.empty((len(uv), 3)), np.empty((len(uv), 3))
    P0[near], P1[near] = transform_points(invert_pose(T_wc0), X0), transform_points(invert_pose(T_wc1), X1)
    P0[~near], P1[~near] = d_w @ T_wc0[:3, :3], d_w @ T_wc1[:3, :3]
    truth = (project(K, P1)[0] - project(K, P0)[0]) / h
    return flow, truth, body, static


def _assert_matches(flow: np.ndarray, truth: np.ndarray, rel: float = 0.01) -> None:
    err = np.linalg.norm(flow - truth, axis=1)
    speed = np.linalg.norm(truth, axis=1)
    tol = rel * speed + 1e-3 * speed.max()
    assert np.all(err <= tol), (np.max(err / np.maximum(speed, 1e-9)), speed.max())


def _assert_body_motion_matters(flow, truth, static, mask) -> None:
    """On ``mask`` the flow matches the truth while ignoring the body's motion would not."""
    assert mask.sum() > 200
    _assert_matches(flow[mask], truth[mask])
    wrong = np.linalg.norm(static[mask] - truth[mask], axis=1) / np.linalg.norm(truth[mask], axis=1)
    assert np.median(wrong) > 0.2


def test_moving_camera_in_static_scene(room_objects):
    spec = keyframe_scene(MOVING_RIG, room_objects)
    flow, truth, body, _ = _flow_and_truth(spec, t=0.4, h=1e-4, index=0)
    sky = body < 0
    assert 200 < sky.sum() < 0.5 * len(sky)  # points at infinity are checked too
    assert np.median(np.linalg.norm(truth, axis=1)) > 20.0
    _assert_matches(flow, truth)


def test_mocap_body_on_a_path(room_objects):
    spec = keyframe_scene(MOVING_RIG, [*room_objects, PATH_BOX])
    flow, truth, body, static = _flow_and_truth(spec, t=0.3, h=1e-4, index=0)
    _assert_matches(flow, truth)
    _assert_body_motion_matters(flow, truth, static, body == build_scene(spec).model.body("mover").id)


def test_thrown_free_body(room_objects):
    spec = _with_physics(
        keyframe_scene(MOVING_RIG, [*room_objects, FREE_CUBE]), timestep=1e-4, gravity=(0.0, 0.0, 0.0)
    )
    flow, truth, body, static = _flow_and_truth(spec, t=0.02, h=1e-4, index=0)
    _assert_matches(flow, truth)
    _assert_body_motion_matters(flow, truth, static, body == build_scene(spec).model.body("thrown").id)


def test_right_camera_of_a_stereo_rig(room_objects):
    spec = keyframe_scene(MOVING_RIG, [*room_objects, PATH_BOX], mode="stereo", baseline=0.3)
    flow, truth, body, static = _flow_and_truth(spec, t=0.5, h=1e-4, index=1)
    _assert_matches(flow, truth)
    _assert_body_motion_matters(flow, truth, static, body == build_scene(spec).model.body("mover").id)


def test_free_body_twist_is_current_after_steps(room_objects):
    """Under gravity the velocity changes every step: stale ``cvel`` would be one step (9.8 mm/s) off."""
    spec = keyframe_scene(MOVING_RIG, [*room_objects, FREE_CUBE])
    with FrameStream(build_scene(spec)) as stream:
        sim = stream.sim
        sim.advance_to(0.0305)
        body_id = sim.model.body("thrown").id
        origin, v, w = body_twists(sim)[body_id]
        dof = sim.model.jnt_dofadr[sim.model.body_jntadr[body_id]]
        qvel = sim.data.qvel[dof : dof + 6]  # free joint: origin velocity in world, angular in body frame
        np.testing.assert_allclose(origin, sim.data.xpos[body_id])
        np.testing.assert_allclose(v, qvel[:3], atol=1e-12)
        np.testing.assert_allclose(w, sim.data.xmat[body_id].reshape(3, 3) @ qvel[3:], atol=1e-12)


@pytest.mark.parametrize("segmentation", [False, True])
def test_static_camera_and_scene_give_zero_speed(room_objects, segmentation):
    spec = keyframe_scene(MOVING_RIG[:1], room_objects, mode="stereo")
    with FrameStream(build_scene(spec), segmentation=segmentation) as stream:
        frame = stream.render_at(0.5)
        assert max_image_speed(frame, stream.sim) == 0.0
        stream.sim.advance_to(0.6)
        with pytest.raises(EtsimError, match="velocities differ"):
            max_image_speed(frame, stream.sim)


def test_max_image_speed_is_the_largest_over_both_views(room_objects):
    spec = keyframe_scene(MOVING_RIG, [*room_objects, PATH_BOX], mode="stereo", baseline=0.3)
    with FrameStream(build_scene(spec), segmentation=True) as stream:
        frame = stream.render_at(0.5)
        bodies = body_twists(stream.sim)
        speeds = [
            np.linalg.norm(image_flow(view, camera_twist(stream.sim, i), bodies, 2), axis=-1).max()
            for i, view in enumerate(frame.views)
        ]
        assert max_image_speed(frame, stream.sim, stride=2) == pytest.approx(max(speeds), rel=1e-12)


def test_next_render_time_clamps_and_stops_at_the_boundary():
    kw = {"min_dt": 1e-5, "max_dt": 1e-3, "t_stop": 1.0}
    assert next_render_time(0.5, 0.0, **kw) == 0.5 + 1e-3
    assert next_render_time(0.5, 1e3, **kw) == pytest.approx(0.5 + 0.5e-3)
    assert next_render_time(0.5, 1e3, bound_px=0.25, **kw) == pytest.approx(0.5 + 0.25e-3)
    assert next_render_time(0.5, 1e9, **kw) == 0.5 + 1e-5
    assert next_render_time(0.5, np.inf, **kw) == 0.5 + 1e-5
    assert next_render_time(0.9995, 0.0, **kw) == 1.0
    assert next_render_time(1.0 - 1e-7, 1e9, **kw) == 1.0
    t, n = 0.0, 0
    while t < 1.0:
        t, n = next_render_time(t, 0.0, **kw), n + 1
    assert t == 1.0 and n == pytest.approx(1000, abs=1)
    with pytest.raises(EtsimError, match="t_stop"):
        next_render_time(1.0, 0.0, **kw)
    with pytest.raises(ConfigError, match="speed_px_s"):
        next_render_time(0.5, float("nan"), **kw)
    with pytest.raises(ConfigError, match="min_dt"):
        next_render_time(0.5, 1.0, min_dt=1e-3, max_dt=1e-4, t_stop=1.0)
