"""Rendered depth, poses and segmentation checked against geometry computed by hand."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from conftest import keyframe_scene, look_at
from scipy.ndimage import map_coordinates

from etsim.geometry import backproject, intrinsics_from_fovy, invert_pose, project, transform_points
from etsim.render import FrameStream
from etsim.scene import build_scene

POSES = [((-0.4, -1.2, 1.1), (0.2, 1.5, 0.4)), ((0.5, -1.0, 1.3), (-0.1, 1.4, 0.5))]


def _render(spec, times, segmentation=False):
    with FrameStream(build_scene(spec), segmentation=segmentation) as stream:
        return list(stream.frames(np.asarray(times, float)))


def test_pose_and_intrinsics_match_the_spec(room_objects):
    spec = keyframe_scene(POSES, room_objects)
    frames = _render(spec, [0.0, 1.0])
    for frame, (pos, target) in zip(frames, POSES, strict=True):
        np.testing.assert_allclose(frame.left.T_wc[:3, :3], look_at(pos, target), atol=1e-9)
        np.testing.assert_allclose(frame.left.T_wc[:3, 3], pos, atol=1e-9)
    fy = 0.5 * 120 / np.tan(np.radians(30))
    np.testing.assert_allclose(frames[0].left.K, [[fy, 0, 79.5], [0, fy, 59.5], [0, 0, 1]])


def test_depth_reprojects_between_frames(room_objects):
    """Points lifted from frame 0's depth land, in frame 1, on frame 1's depth (1 mm at 2 m, sub-pixel).

    On the slanted surfaces sampled, depth changes by several mm per pixel, so a lateral misregistration
    of 0.2 px would already break the depth tolerance: the check is sub-pixel as well as metric.
    """
    f0, f1 = _render(keyframe_scene(POSES, room_objects), [0.0, 1.0])
    K = f0.left.K
    H, W = f0.left.depth.shape
    v, u = np.mgrid[4 : H - 4 : 3, 4 : W - 4 : 3]
    uv = np.stack([u.ravel(), v.ravel()], 1).astype(float)
    z0 = f0.left.depth[v.ravel(), u.ravel()].astype(float)
    gy, gx = np.gradient(f0.left.depth.astype(float))
    grad = np.hypot(gx, gy)[v.ravel(), u.ravel()]
    smooth = (np.abs(cv2.Laplacian(f0.left.depth, cv2.CV_32F))[v.ravel(), u.ravel()] < 1e-3) & (z0 < 10)
    X_w = transform_points(f0.left.T_wc, backproject(K, uv[smooth], z0[smooth]))
    uv1, z1 = project(K, transform_points(invert_pose(f1.left.T_wc), X_w))
    inside = (uv1[:, 0] > 2) & (uv1[:, 0] < W - 3) & (uv1[:, 1] > 2) & (uv1[:, 1] < H - 3)
    d1 = map_coordinates(f1.left.depth.astype(float), [uv1[inside, 1], uv1[inside, 0]], order=1)
    rel = np.abs(d1 - z1[inside]) / z1[inside]
    visible = rel < 0.02  # the rest is occluded in frame 1
    assert visible.sum() > 500
    assert np.median(grad[smooth][inside][visible]) > 0.004  # m/px: a 0.2 px shift would cost > 0.8 mm
    tol = 1e-3 / 2.0  # 1 mm at 2 m, relative
    assert np.quantile(rel[visible], 0.99) < tol, np.quantile(rel[visible], [0.5, 0.99])


def test_box_corners_project_onto_the_box_in_segmentation(room_objects):
    """A box's hand-computed corners bound, to a pixel, the region that segmentation labels as it."""
    spec = keyframe_scene(POSES, room_objects)
    (frame,) = _render(spec, [0.0], segmentation=True)
    model = build_scene(spec).model
    slab_geom = model.body("slab").geomadr[0]
    c, s = np.cos(np.radians(35)), np.sin(np.radians(35))
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    half = np.array([0.4, 0.25, 0.3])
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
    corners = (signs * half) @ R.T + np.array([0.3, 1.2, 0.3])
    uv, _ = project(frame.left.K, transform_points(invert_pose(frame.left.T_wc), corners))
    mask = frame.left.geom_id == slab_geom
    ys, xs = np.nonzero(mask)
    assert xs.size > 200
    # the silhouette of a convex box is the hull of its projected corners: same bounds, to one pixel
    np.testing.assert_allclose(
        [xs.min(), xs.max(), ys.min(), ys.max()],
        [uv[:, 0].min(), uv[:, 0].max(), uv[:, 1].min(), uv[:, 1].max()],
        atol=1.0,
    )
    centre = uv.mean(axis=0)
    hull = cv2.convexHull(uv.astype(np.float32)).reshape(-1, 2)
    for p in hull:  # just inside each silhouette corner is the box
        q = p + 2.0 * (centre - p) / np.linalg.norm(centre - p)
        assert mask[round(q[1]), round(q[0])]
    assert (frame.left.body_id[mask] == model.body("slab").id).all()


def _ncc_disparity(left: np.ndarray, right: np.ndarray, u: int, v: int, max_d: int, r: int = 6) -> float:
    """Sub-pixel disparity of left patch (u, v) found along row v of the right image (NCC + parabola)."""
    tpl = left[v - r : v + r + 1, u - r : u + r + 1]
    strip = right[v - r : v + r + 1, u - r - max_d : u + r + 1]
    score = cv2.matchTemplate(strip, tpl, cv2.TM_CCOEFF_NORMED)[0]
    i = int(np.argmax(score))
    if 0 < i < len(score) - 1:
        a, b, c = score[i - 1 : i + 2]
        i = i + 0.5 * (a - c) / (a - 2 * b + c)
    return max_d - i


@pytest.mark.parametrize("baseline", [0.06, 0.12])
def test_stereo_disparity_is_fx_b_over_z(baseline):
    """Block matching of the rendered right image finds the disparity fx * b / Z of the left depth."""
    objects = [
        {"name": "wall", "shape": "box", "size": (6, 0.1, 4), "pos": (0, 2.0, 1.0), "material": "m"},
        {"name": "cube", "shape": "box", "size": (0.5, 0.5, 0.5), "pos": (0.4, 1.2, 1.0), "material": "m"},
    ]
    poses = [((0.0, 0.0, 1.0), (0.0, 2.0, 1.0))]
    spec = keyframe_scene(poses, objects, width=200, height=150, mode="stereo", baseline=baseline)
    (frame,) = _render(spec, [0.0])
    K = frame.left.K
    assert np.allclose(frame.left.K, intrinsics_from_fovy(60.0, 200, 150))
    expected_right = frame.left.T_wc.copy()
    expected_right[:3, 3] += frame.left.T_wc[:3, 0] * baseline
    np.testing.assert_allclose(frame.right.T_wc, expected_right, atol=1e-9)
    L = frame.left.gray.astype(np.float32)
    Rg = frame.right.gray.astype(np.float32)
    errors = []
    for v in range(20, 130, 7):
        for u in range(60, 190, 7):
            Z = float(frame.left.depth[v, u])
            if np.ptp(frame.left.depth[v - 6 : v + 7, u - 6 : u + 7]) > 0.01:
                continue  # patch straddles a depth edge
            errors.append(_ncc_disparity(L, Rg, u, v, max_d=40) - K[0, 0] * baseline / Z)
    errors = np.abs(errors)
    assert len(errors) > 100
    assert np.median(errors) < 0.1 and np.quantile(errors, 0.9) < 0.3, np.quantile(errors, [0.5, 0.9])
