"""Input checks shared by the VO modules: arrays of poses, points and timestamps, or an error naming them.

Each check returns a float64 copy-or-view the caller can trust, so the numeric code below never meets a
wrong shape or a NaN deep inside an SVD.
"""

from __future__ import annotations

import numpy as np

from etsim.errors import EtsimError

#: How far ``R^T R`` may be from the identity (and the bottom row from ``[0, 0, 0, 1]``) in a rigid pose.
ORTHONORMAL_TOL = 1e-6


def bad_indices(mask: np.ndarray) -> str:
    """The first few indices where ``mask`` is true, as text for an error message."""
    idx = np.flatnonzero(mask)
    return ", ".join(str(int(i)) for i in idx[:5]) + (" ..." if idx.size > 5 else "")


def as_poses(value: object, name: str) -> np.ndarray:
    """Return ``value`` as (T, 4, 4) float64 rigid poses; raise :class:`EtsimError` naming ``name`` if not.

    Checked: shape, finiteness, bottom row ``[0, 0, 0, 1]``, rotation orthonormal (``ORTHONORMAL_TOL``)
    with determinant +1.
    """
    T = np.asarray(value, dtype=np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise EtsimError(f"{name}: expected poses of shape (T, 4, 4), got {T.shape}")
    finite = np.isfinite(T).all(axis=(1, 2))
    if not finite.all():
        raise EtsimError(f"{name}: NaN or inf in poses {bad_indices(~finite)}")
    bottom_ok = np.abs(T[:, 3] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1) <= ORTHONORMAL_TOL
    if not bottom_ok.all():
        raise EtsimError(f"{name}: bottom row is not [0, 0, 0, 1] in poses {bad_indices(~bottom_ok)}")
    R = T[:, :3, :3]
    ortho_err = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
    rigid = (ortho_err <= ORTHONORMAL_TOL) & (np.linalg.det(R) > 0)
    if not rigid.all():
        raise EtsimError(f"{name}: rotation part is not a proper rotation in poses {bad_indices(~rigid)}")
    return T


def as_points(value: object, name: str) -> np.ndarray:
    """Return ``value`` as (N, 3) finite float64 points; raise :class:`EtsimError` naming ``name`` if not."""
    P = np.asarray(value, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise EtsimError(f"{name}: expected points of shape (N, 3), got {P.shape}")
    finite = np.isfinite(P).all(axis=1)
    if not finite.all():
        raise EtsimError(f"{name}: NaN or inf in points {bad_indices(~finite)}")
    return P


def as_times(value: object, name: str, length: int) -> np.ndarray:
    """Return ``value`` as (length,) finite, strictly increasing float64 seconds, or raise naming ``name``."""
    t = np.asarray(value, dtype=np.float64)
    if t.shape != (length,):
        raise EtsimError(f"{name}: expected timestamps of shape ({length},), got {t.shape}")
    if not np.isfinite(t).all():
        raise EtsimError(f"{name}: NaN or inf in timestamps {bad_indices(~np.isfinite(t))}")
    back = np.diff(t) <= 0
    if back.any():
        raise EtsimError(f"{name}: timestamps are not strictly increasing after index {bad_indices(back)}")
    return t
