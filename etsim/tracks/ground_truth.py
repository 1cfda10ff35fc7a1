"""Ground-truth 3D feature tracks from the simulator: points fixed on bodies, observed per render tick.

A point is anchored once, from a rendered view's depth and segmentation, in the frame of the body it
lies on; at any later sim time its world position follows that body's pose exactly (``MjData.xpos`` /
``xmat``), and its projection, depth, disparity and visibility in the views rendered for that time are
computed from it (EvD / PointOdyssey-style labels).

Visibility: a point is visible in a view when it is in front of the camera (``z > 0``), projects inside
``[0, W-1] x [0, H-1]``, and the view's rendered depth, bilinearly interpolated at the projection, agrees
with the point's ``z`` within ``max(depth_tol_m, depth_tol_rel * z)``. Bilinear interpolation keeps
grazing surfaces (metres of depth per pixel far away) within tolerance, and at a silhouette it blends
two surfaces, so points right at a depth edge count as occluded (the conservative side).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from etsim.errors import ConfigError, EtsimError
from etsim.geometry import backproject, bilinear_sample, invert_pose, project, transform_points
from etsim.render.flow import FAR_DEPTH_M
from etsim.render.frame import CameraView
from etsim.sim import SceneSim

#: Shi-Tomasi settings: corner quality relative to the strongest corner, and the structure-tensor window.
_QUALITY_LEVEL = 0.01
_BLOCK_SIZE = 3


def _surface_mask(view: CameraView) -> np.ndarray:
    """(H, W) bool: pixels that see geometry (finite depth short of the far plane, a geom if segmented)."""
    mask = np.isfinite(view.depth) & (view.depth < FAR_DEPTH_M)
    if view.body_id is not None:
        mask &= view.body_id >= 0
    return mask


def detect_candidates(
    view: CameraView,
    n: int,
    rng: np.random.Generator,
    *,
    uniform_share: float = 0.3,
    min_distance_px: float = 7,
    border_px: int = 15,
) -> np.ndarray:
    """Pick up to ``n`` pixels (M, 2) float64 to track: Shi-Tomasi corners plus uniform pixels.

    The uniform share keeps flat regions represented; every pixel is ``border_px`` from the image edge
    (a 31 x 31 patch fits with the default) and sees geometry. Same ``rng`` state, same pixels.
    """
    if n < 0:
        raise ConfigError(f"n: must be a non-negative number of points, got {n}")
    if not 0.0 <= uniform_share <= 1.0:
        raise ConfigError(f"uniform_share: must lie in [0, 1], got {uniform_share}")
    H, W = view.depth.shape
    if border_px < 0 or 2 * border_px >= min(H, W):
        raise ConfigError(f"border_px: must leave part of the {W} x {H} image, got {border_px}")
    mask = _surface_mask(view)
    mask[:border_px] = False
    mask[H - border_px :] = False
    mask[:, :border_px] = False
    mask[:, W - border_px :] = False
    n_corners = round((1.0 - uniform_share) * n)
    corners = np.zeros((0, 2), dtype=np.int64)
    if n_corners > 0:  # maxCorners = 0 would mean "no limit" to OpenCV
        # display encoding (gamma 1/2.2) spreads dark texture over the 8-bit range, as a screen shows it
        img = np.round(255.0 * np.clip(view.gray, 0.0, 1.0) ** (1 / 2.2)).astype(np.uint8)
        found = cv2.goodFeaturesToTrack(
            img,
            maxCorners=n_corners,
            qualityLevel=_QUALITY_LEVEL,
            minDistance=float(min_distance_px),
            mask=mask.astype(np.uint8),
            blockSize=_BLOCK_SIZE,
        )
        if found is not None:
            corners = np.round(found.reshape(-1, 2)).astype(np.int64)
    free = mask.copy()
    free[corners[:, 1], corners[:, 0]] = False
    pool = np.flatnonzero(free)
    picked = rng.choice(pool, size=min(n - len(corners), pool.size), replace=False)
    uniform = np.stack([picked % W, picked // W], axis=1)
    return np.concatenate([corners, uniform]).astype(np.float64)


#: Every body's world pose at one time: origins (B, 3) and rotations (B, 3, 3) (``MjData.xpos``, ``xmat``).
BodyPoses = tuple[np.ndarray, np.ndarray]


def body_poses(sim: SceneSim) -> BodyPoses:
    """A copy of every body's pose at the sim's current time (kept per step, the sim moves on)."""
    return sim.data.xpos.copy(), sim.data.xmat.reshape(-1, 3, 3).copy()


def _poses_of(poses: BodyPoses, body_id: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (M, 3, 3) and origins (M, 3) of the given bodies."""
    xpos, xmat = poses
    return xmat[body_id], xpos[body_id]


@dataclass(frozen=True)
class BodyPoints:
    """Points fixed on bodies: each stored in its body's frame, so it moves exactly as the body does."""

    body_id: np.ndarray  # (M,) int32, MuJoCo body ids (0 = world: static geometry)
    local: np.ndarray  # (M, 3) float64, metres, in the body frame

    def __len__(self) -> int:
        return len(self.body_id)

    @classmethod
    def anchor(cls, view: CameraView, xy: np.ndarray, poses: BodyPoses) -> BodyPoints:
        """Lift pixels ``xy`` (M, 2) of ``view`` onto their bodies, posed as when the view was rendered.

        ``xy`` is rounded to whole pixels first, so the depth read there belongs to that exact position.
        Without segmentation every point is taken to lie on the world body.
        """
        H, W = view.depth.shape
        px = np.round(np.asarray(xy, dtype=np.float64).reshape(-1, 2)).astype(np.int64)
        outside = (px[:, 0] < 0) | (px[:, 0] > W - 1) | (px[:, 1] < 0) | (px[:, 1] > H - 1)
        if outside.any():
            raise EtsimError(f"xy: {int(outside.sum())} points lie outside the {W} x {H} image")
        u, v = px[:, 0], px[:, 1]
        if not _surface_mask(view)[v, u].all():
            raise EtsimError("xy: some points see no geometry (far plane or no geom); anchor only surfaces")
        z = view.depth[v, u].astype(np.float64)
        world = transform_points(view.T_wc, backproject(view.K, px.astype(np.float64), z))
        body_id = np.zeros(len(px), np.int32) if view.body_id is None else view.body_id[v, u].astype(np.int32)
        R_wb, p_wb = _poses_of(poses, body_id)
        local = np.einsum("mji,mj->mi", R_wb, world - p_wb)  # R_wb^T (X - p)
        return cls(body_id=body_id, local=local)

    def world(self, poses: BodyPoses) -> np.ndarray:
        """World positions (M, 3) with the bodies at ``poses``."""
        R_wb, p_wb = _poses_of(poses, self.body_id)
        return np.einsum("mij,mj->mi", R_wb, self.local) + p_wb


@dataclass(frozen=True)
class Observation:
    """What the views of one tick show of a set of body points (left camera unless named right)."""

    xy: np.ndarray  # (M, 2) float64, pixels, left image
    world: np.ndarray  # (M, 3) float64, metres, world frame
    cam: np.ndarray  # (M, 3) float64, metres, left camera frame (OpenCV)
    depth: np.ndarray  # (M,) float64, the point's planar z in the left camera
    disparity: np.ndarray | None  # (M,) float64, fx b / z in pixels (NaN behind the camera); None if mono
    visible: np.ndarray  # (M,) bool, in front, inside the left image and not occluded
    visible_right: np.ndarray | None  # (M,) bool, the same test in the right view; None if mono
    body_id: np.ndarray  # (M,) int32


def _project_and_test(
    view: CameraView, world: np.ndarray, depth_tol_m: float, depth_tol_rel: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Camera-frame points, pixels and visibility of world points in one rendered view."""
    cam = transform_points(invert_pose(view.T_wc), world)
    with np.errstate(divide="ignore", invalid="ignore"):
        xy, z = project(view.K, cam)
    H, W = view.depth.shape
    visible = (z > 0) & (xy[:, 0] >= 0) & (xy[:, 0] <= W - 1) & (xy[:, 1] >= 0) & (xy[:, 1] <= H - 1)
    idx = np.flatnonzero(visible)
    rendered = bilinear_sample(view.depth, xy[idx])
    z_in = z[idx]
    visible[idx] = np.abs(rendered - z_in) <= np.maximum(depth_tol_m, depth_tol_rel * z_in)
    return cam, xy, visible


def observe(
    points: BodyPoints,
    poses: BodyPoses,
    views: list[CameraView],
    *,
    depth_tol_m: float = 0.02,
    depth_tol_rel: float = 0.01,
) -> Observation:
    """Observe ``points`` with the bodies at ``poses`` in ``views`` rendered then (left, [right]).

    Moving bodies carry their points exactly; visibility follows the module docstring's depth test.
    """
    if not 1 <= len(views) <= 2:
        raise EtsimError(f"views: need the left view and optionally the right one, got {len(views)}")
    world = points.world(poses)
    cam, xy, visible = _project_and_test(views[0], world, depth_tol_m, depth_tol_rel)
    z = cam[:, 2]
    disparity = visible_right = None
    if len(views) == 2:
        fx = views[0].K[0, 0]
        baseline = float(np.linalg.norm(views[1].T_wc[:3, 3] - views[0].T_wc[:3, 3]))
        with np.errstate(divide="ignore"):
            disparity = np.where(z > 0, fx * baseline / z, np.nan)
        _, _, visible_right = _project_and_test(views[1], world, depth_tol_m, depth_tol_rel)
    return Observation(
        xy=xy,
        world=world,
        cam=cam,
        depth=z,
        disparity=disparity,
        visible=visible,
        visible_right=visible_right,
        body_id=points.body_id,
    )
