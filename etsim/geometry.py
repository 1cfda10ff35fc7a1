"""Frames, intrinsics and projections shared by every layer (docs/design.md §2).

Camera frames are OpenCV's (x right, y down, z forward); ``T_wc`` maps camera to world. MuJoCo
cameras look along -z with y up, so ``R_wc_cv = R_wc_mj @ diag(1, -1, -1)``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

#: Rotation from a MuJoCo camera frame to an OpenCV camera frame (and back: it is its own inverse).
MJ_TO_CV = np.diag([1.0, -1.0, -1.0])


def intrinsics_from_fovy(fovy_deg: float, width: int, height: int) -> np.ndarray:
    """Return the (3, 3) pinhole ``K`` of a MuJoCo camera with vertical field of view ``fovy_deg``.

    Square pixels; pixel centres at integer coordinates, so the principal point is ``((W-1)/2, (H-1)/2)``.
    """
    fy = 0.5 * height / np.tan(np.radians(fovy_deg) / 2.0)
    return np.array([[fy, 0.0, (width - 1) / 2.0], [0.0, fy, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def make_pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Stack a rotation (3, 3) and a translation (3,) into a (4, 4) float64 pose."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def invert_pose(T: np.ndarray) -> np.ndarray:
    """Invert rigid poses (..., 4, 4) without a general matrix inverse."""
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def pose_root(T: np.ndarray, n: int) -> np.ndarray:
    """The constant per-step motion ``M`` (4, 4) with ``M^n = T``: the rotation's angle split evenly (scipy).

    With ``R = rot(angle / n)``, ``n`` steps move by ``(I + R + ... + R^(n-1)) t``; that sum is solved for
    ``t``. Used to spread a motion measured over ``n`` steps back onto the steps.
    """
    if n < 1:
        raise ValueError(f"pose_root: n must be >= 1, got {n}")
    if n == 1:
        return np.array(T, dtype=np.float64)
    R = Rotation.from_rotvec(Rotation.from_matrix(T[:3, :3]).as_rotvec() / n).as_matrix()
    powers = np.eye(3)
    total = np.zeros((3, 3))
    for _ in range(n):
        total += powers
        powers = powers @ R
    return make_pose(R, np.linalg.solve(total, T[:3, 3]))


def transform_points(T: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) pose to points (N, 3)."""
    return P @ T[:3, :3].T + T[:3, 3]


def project(K: np.ndarray, P_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project camera-frame points (N, 3) to pixels; return ``(uv (N, 2), z (N,))``."""
    z = P_c[:, 2]
    uv = (P_c[:, :2] / z[:, None]) * np.array([K[0, 0], K[1, 1]]) + np.array([K[0, 2], K[1, 2]])
    return uv, z


def backproject(K: np.ndarray, uv: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Lift pixels (N, 2) with planar depth ``z`` (N,) to camera-frame points (N, 3)."""
    x = (uv[:, 0] - K[0, 2]) / K[0, 0] * z
    y = (uv[:, 1] - K[1, 2]) / K[1, 1] * z
    return np.stack([x, y, z], axis=1)


def quat_wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion in MuJoCo's (w, x, y, z) order (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=np.float64)
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def matrix_to_quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix."""
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q


def bilinear_sample(image: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear samples (M,) float64 of a (H, W) image at pixel points (M, 2) inside [0, W-1] x [0, H-1]."""
    H, W = image.shape
    x0 = np.clip(np.floor(xy[:, 0]).astype(np.int64), 0, max(W - 2, 0))
    y0 = np.clip(np.floor(xy[:, 1]).astype(np.int64), 0, max(H - 2, 0))
    x1, y1 = np.minimum(x0 + 1, W - 1), np.minimum(y0 + 1, H - 1)
    fx, fy = xy[:, 0] - x0, xy[:, 1] - y0
    img = image.astype(np.float64)
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bottom = img[y1, x0] * (1 - fx) + img[y1, x1] * fx
    return top * (1 - fy) + bottom * fy
