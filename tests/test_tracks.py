"""Ground-truth tracks against geometry computed independently from the trajectories and the depth maps."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import keyframe_scene
from scipy.ndimage import map_coordinates

from etsim.errors import EtsimError
from etsim.geometry import backproject, invert_pose, make_pose, project, transform_points
from etsim.render import FrameStream
from etsim.render.flow import FAR_DEPTH_M
from etsim.scene import build_scene
from etsim.tracks.ground_truth import BodyPoints, body_poses, detect_candidates, observe

POSES = [((-0.4, -1.2, 1.1), (0.2, 1.5, 0.4)), ((0.5, -1.0, 1.3), (-0.1, 1.4, 0.5))]
SIZE = {"width": 160, "height": 120}
PATH_BOX = {
    "name": "mover",
    "shape": "box",
    "size": (0.5, 0.4, 0.4),
    "pos": (0.0, 1.0, 1.0),
    "material": "m",
    "motion": {
        "kind": "path",
        "waypoints": [(0.0, 1.0, 1.0), (0.3, 1.2, 1.15), (-0.25, 1.1, 0.9)],
        "spin_axis": (0.3, 1.0, 0.2),
        "spin_rate_deg_s": 90.0,
        "max_speed": 0.8,
        "max_accel": 2.0,
    },
}
WALL = {"name": "wall", "shape": "box", "size": (8, 0.1, 6), "pos": (0, 3, 1), "material": "m"}
PILLAR = {"name": "pillar", "shape": "box", "size": (0.3, 0.3, 0.3), "pos": (0.75, 1.0, 1.0), "material": "m"}


def _pixels(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    px = np.round(xy).astype(int)
    return px[:, 0], px[:, 1]


def _lift(view, xy: np.ndarray) -> np.ndarray:
    """World points under the rounded pixels of ``xy``, from ``view``'s depth."""
    u, v = _pixels(xy)
    uv = np.stack([u, v], 1).astype(float)
    return transform_points(view.T_wc, backproject(view.K, uv, view.depth[v, u].astype(float)))


def _bilinear(depth: np.ndarray, xy: np.ndarray) -> np.ndarray:
    return map_coordinates(depth.astype(float), [xy[:, 1], xy[:, 0]], order=1, mode="nearest")


def _inside(xy: np.ndarray, W: int, H: int) -> np.ndarray:
    return (xy[:, 0] >= 0) & (xy[:, 0] <= W - 1) & (xy[:, 1] >= 0) & (xy[:, 1] <= H - 1)


def test_static_points_reproject_with_the_moving_camera(room_objects):
    spec = keyframe_scene(POSES, room_objects, **SIZE)
    scene = build_scene(spec)
    with FrameStream(scene, segmentation=True) as stream:
        f0 = stream.render_at(0.0)
        xy = detect_candidates(f0.left, 120, np.random.default_rng(0))
        points = BodyPoints.anchor(f0.left, xy, body_poses(stream.sim))
        first = observe(points, body_poses(stream.sim), [f0.left])
        f1 = stream.render_at(0.6)
        obs = observe(points, body_poses(stream.sim), [f1.left])
    # at the anchor tick every point sits exactly on its rounded pixel and is visible
    np.testing.assert_allclose(first.xy, np.round(xy), atol=1e-6)
    assert first.visible.all()
    X0 = _lift(f0.left, xy)
    np.testing.assert_allclose(obs.world, X0, atol=1e-9)
    uv, z = project(scene.K, transform_points(invert_pose(scene.trajectory.pose(0.6)), X0))
    H, W = f1.left.depth.shape
    np.testing.assert_allclose(obs.xy, uv, atol=1e-6)
    np.testing.assert_allclose(obs.depth, z, atol=1e-9)
    assert obs.visible.sum() > 0.6 * len(xy)
    # observe() compares bilinear depth with z: within max(2 cm, 1 %) exactly for the visible points
    err = np.abs(_bilinear(f1.left.depth, obs.xy) - obs.depth)
    np.testing.assert_array_equal(obs.visible, _inside(obs.xy, W, H) & (err <= np.maximum(0.02, 0.01 * z)))
    # and, away from depth edges (where the blend of two surfaces may pass), the match is sub-millimetre
    assert np.quantile(err[obs.visible], 0.9) < 1e-3 and np.median(err[obs.visible]) < 2e-4
    assert obs.disparity is None and obs.visible_right is None


def test_points_on_a_mocap_body_follow_it(room_objects):
    spec = keyframe_scene(POSES[:1], [*room_objects, PATH_BOX], **SIZE)
    scene = build_scene(spec)
    mover = scene.model.body("mover").id
    traj = next(b.trajectory for b in scene.moving if b.name == "mover")
    t0, t1 = 0.0, 0.4
    with FrameStream(scene, segmentation=True) as stream:
        f0 = stream.render_at(t0)
        xy = np.argwhere(f0.left.body_id == mover)[::4, ::-1].astype(float)
        assert len(xy) > 50
        points = BodyPoints.anchor(f0.left, xy, body_poses(stream.sim))
        f1 = stream.render_at(t1)
        obs = observe(points, body_poses(stream.sim), [f1.left])
    assert (obs.body_id == mover).all()
    X1 = transform_points(traj.pose(t1) @ invert_pose(traj.pose(t0)), _lift(f0.left, xy))
    np.testing.assert_allclose(obs.world, X1, atol=1e-9)
    assert np.linalg.norm(X1 - _lift(f0.left, xy), axis=1).min() > 0.05  # the body did move
    assert obs.visible.sum() > 0.3 * len(xy)
    u1, v1 = _pixels(obs.xy[obs.visible])
    assert (f1.left.body_id[v1, u1] == mover).all()


def test_occluded_point_is_invisible():
    """A wall point seen at t = 0 and 2 is hidden at t = 1 by a pillar on the line of sight."""
    target = (0.0, 3.0, 1.0) - np.array([0.0, 0.05, 0.0])  # on the wall's front face
    poses = [
        ((0.0, -1.0, 1.0), tuple(target)),
        ((1.5, -1.0, 1.0), tuple(target)),
        ((-1.5, -1.0, 1.0), tuple(target)),
    ]
    spec = keyframe_scene(poses, [WALL, PILLAR], **SIZE)
    H, W = 120, 160
    centre = np.round([[(W - 1) / 2, (H - 1) / 2]])
    with FrameStream(build_scene(spec), segmentation=True) as stream:
        views = [stream.render_at(0.0).left]
        points = BodyPoints.anchor(views[0], centre, body_poses(stream.sim))
        wall_point = points.world(body_poses(stream.sim))
        seen = [observe(points, body_poses(stream.sim), views)]
        for t in (1.0, 2.0):
            views.append(stream.render_at(t).left)
            seen.append(observe(points, body_poses(stream.sim), views[-1:]))
        pillar = stream.scene.model.body("pillar").id
    assert [bool(o.visible[0]) for o in seen] == [True, False, True]
    np.testing.assert_allclose(seen[1].world, wall_point)
    assert seen[1].depth[0] > 0 and _inside(seen[1].xy, W, H)[0]
    u, v = _pixels(seen[1].xy)
    assert views[1].body_id[v[0], u[0]] == pillar  # the pillar covers the point's pixel, well in front
    assert views[1].depth[v[0], u[0]] < seen[1].depth[0] - 1.0


def test_out_of_image_and_behind_the_camera_are_invisible():
    poses = [
        ((0.0, -1.0, 1.0), (0.0, 3.0, 1.0)),
        ((0.0, -1.0, 1.0), (2.5, 3.0, 1.0)),
        ((0.0, -1.0, 1.0), (0.0, -5.0, 1.0)),
    ]
    spec = keyframe_scene(poses, [WALL], **SIZE)
    scene = build_scene(spec)
    H, W = 120, 160
    v, u = np.mgrid[10 : H - 10 : 6, 10 : W - 10 : 6]
    xy = np.stack([u.ravel(), v.ravel()], 1).astype(float)
    with FrameStream(scene, segmentation=True) as stream:
        f0 = stream.render_at(0.0)
        points = BodyPoints.anchor(f0.left, xy, body_poses(stream.sim))
        view = stream.render_at(1.0).left
        turned = observe(points, body_poses(stream.sim), [view])
        view = stream.render_at(2.0).left
        behind = observe(points, body_poses(stream.sim), [view])
    X = _lift(f0.left, xy)
    uv, z = project(scene.K, transform_points(invert_pose(scene.trajectory.pose(1.0)), X))
    inside = _inside(uv, W, H) & (z > 0)
    assert 0.2 < inside.mean() < 0.8
    np.testing.assert_array_equal(turned.visible, inside)  # a bare wall: nothing occludes
    assert (behind.depth < 0).all() and not behind.visible.any()
    assert _inside(behind.xy, W, H).any()  # mirrored through the centre, they would "land" in the image


def test_stereo_disparity_and_right_view(room_objects):
    b = 0.2
    spec = keyframe_scene(POSES, [*room_objects, PATH_BOX], mode="stereo", baseline=b, **SIZE)
    scene = build_scene(spec)
    with FrameStream(scene, segmentation=True) as stream:
        f0 = stream.render_at(0.0)
        xy = detect_candidates(f0.left, 120, np.random.default_rng(2))
        points = BodyPoints.anchor(f0.left, xy, body_poses(stream.sim))
        f1 = stream.render_at(0.5)
        obs = observe(points, body_poses(stream.sim), list(f1.views))
    fx = scene.K[0, 0]
    np.testing.assert_allclose(obs.disparity, fx * b / obs.depth, rtol=1e-12)
    T_wr = scene.trajectory.pose(0.5) @ make_pose(np.eye(3), np.array([b, 0.0, 0.0]))
    uv_r, z_r = project(scene.K, transform_points(invert_pose(T_wr), obs.world))
    np.testing.assert_allclose(obs.xy - np.stack([obs.disparity, np.zeros(len(xy))], 1), uv_r, atol=1e-6)
    np.testing.assert_allclose(z_r, obs.depth, atol=1e-9)
    right = obs.visible_right
    assert right.sum() > 0.5 * len(xy)
    assert (right != obs.visible).any()  # the views differ: some points are hidden or outside in one
    err = np.abs(_bilinear(f1.right.depth, uv_r) - z_r)
    np.testing.assert_array_equal(right, _inside(uv_r, 160, 120) & (err <= np.maximum(0.02, 0.01 * z_r)))
    assert np.median(err[right]) < 2e-4


def test_detect_candidates_count_border_seed_and_far_plane():
    box = {"name": "box", "shape": "box", "size": (1.4, 0.6, 1.0), "pos": (0.0, 1.0, 1.0), "material": "m"}
    spec = keyframe_scene([((0.0, -1.0, 1.2), (0.0, 1.0, 1.0))], [box], width=96, height=72)
    with FrameStream(build_scene(spec), segmentation=True) as stream:
        view = stream.render_at(0.0).left
    far = view.depth >= FAR_DEPTH_M
    assert 0.2 < far.mean() < 0.8  # plenty of sky to avoid
    a = detect_candidates(view, 40, np.random.default_rng(7))
    b = detect_candidates(view, 40, np.random.default_rng(7))
    c = detect_candidates(view, 40, np.random.default_rng(8))
    assert a.shape == (40, 2) and a.dtype == np.float64
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert len(np.unique(a, axis=0)) == len(a)
    assert (a >= 15).all() and (a[:, 0] <= 96 - 16).all() and (a[:, 1] <= 72 - 16).all()
    u, v = _pixels(a)
    assert not far[v, u].any() and (view.body_id[v, u] >= 0).all()
    corners = detect_candidates(view, 40, np.random.default_rng(7), uniform_share=0.0)
    uniform = detect_candidates(view, 40, np.random.default_rng(7), uniform_share=1.0)
    assert 0 < len(corners) <= 40 and len(uniform) == 40
    with pytest.raises(EtsimError):
        BodyPoints.anchor(view, np.argwhere(far)[:1, ::-1].astype(float), body_poses(stream.sim))
