"""The EventVO action spaces and the checks an agent's action passes at the env boundary.

Features mode (default), with ``M = max_features``::

    {"ids": Box(0, MAX_ID, (M,), int64),          # feature ids, stable while a feature is tracked
     "points": Box(-MAX_POINT_M, MAX_POINT_M, (M, 3), float32),  # camera frame (OpenCV), metres
     "valid": MultiBinary(M)}                    # 1: this slot holds a feature this step

Pose mode: ``Box((7,))`` ``tx ty tz qx qy qz qw``, the agent's own estimate of ``T_wc`` (metres; the
quaternion is normalised, so any non-zero one is accepted).

What is checked, and what happens (:class:`ActionError` is a ``ValueError`` naming the field):

- not a dict with exactly these keys, a wrong shape, non-integer ids, valid values other than 0/1,
  valid ids outside ``[0, MAX_ID]``, NaN/inf in a valid point or a coordinate beyond ``MAX_POINT_M``,
  an id repeated among valid slots, a NaN/inf or zero-norm pose:
  :class:`ActionError`;
- whatever an invalid slot holds (NaN included) is ignored;
- no valid features, or too few consistent ones: not an error; the odometry repeats its last motion
  (constant velocity) and ``info["vo_ok"]`` is False (``info["n_features"]`` says how many were given);
  a step with no valid feature also keeps the odometry's reference keyframe, so the next step with
  features is fitted against it, and one whose features are all new to it adds them to it at the
  predicted pose (:class:`~etsim.vo.odometry.FeatureOdometry`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from scipy.spatial.transform import Rotation

from etsim.errors import EtsimError
from etsim.geometry import make_pose

#: Largest feature id (int32 range, so any agent's counter fits).
MAX_ID = 2**31 - 1
#: Bound of a camera-frame coordinate and of a pose translation, metres (the render far plane).
MAX_POINT_M = 200.0
FEATURE_KEYS = ("ids", "points", "valid")


class ActionError(EtsimError, ValueError):
    """An agent's action does not fit the action space; the message names the field and the value."""


@dataclass(frozen=True)
class Features:
    """A checked features action: every slot, with ``valid`` telling which to use."""

    ids: np.ndarray  # (M,) int64
    points: np.ndarray  # (M, 3) float64 m, camera frame; invalid slots zeroed
    valid: np.ndarray  # (M,) bool


def feature_space(max_features: int) -> spaces.Dict:
    """The features action space for ``max_features`` slots."""
    m = max_features
    return spaces.Dict(
        {
            "ids": spaces.Box(0, MAX_ID, (m,), np.int64),
            "points": spaces.Box(-MAX_POINT_M, MAX_POINT_M, (m, 3), np.float32),
            "valid": spaces.MultiBinary(m),
        }
    )


def pose_space() -> spaces.Box:
    """The pose action space: ``tx ty tz`` within ``MAX_POINT_M``, a quaternion ``qx qy qz qw`` in [-1, 1]."""
    bound = np.array([MAX_POINT_M] * 3 + [1.0] * 4, dtype=np.float32)
    return spaces.Box(-bound, bound, (7,), np.float32)


def _array(action: Mapping, key: str, shape: tuple[int, ...]) -> np.ndarray:
    """``action[key]`` as an array of ``shape``, or :class:`ActionError`."""
    try:
        value = np.asarray(action[key])
    except (TypeError, ValueError) as err:
        raise ActionError(f"action[{key!r}]: not an array ({err})") from None
    if value.shape != shape:
        raise ActionError(f"action[{key!r}]: expected shape {shape}, got {value.shape}")
    return value


def check_features(action: object, max_features: int) -> Features:
    """Check a features action (module docstring); return it as :class:`Features`."""
    if not isinstance(action, Mapping) or set(action) != set(FEATURE_KEYS):
        got = sorted(action) if isinstance(action, Mapping) else type(action).__name__
        raise ActionError(f"action: expected a dict with keys {list(FEATURE_KEYS)}, got {got}")
    m = max_features
    ids, points, valid = (
        _array(action, "ids", (m,)),
        _array(action, "points", (m, 3)),
        _array(action, "valid", (m,)),
    )
    if not (np.issubdtype(ids.dtype, np.integer) and ids.dtype != np.bool_):
        raise ActionError(f"action['ids']: expected integers, got dtype {ids.dtype}")
    if not (np.issubdtype(points.dtype, np.floating) or np.issubdtype(points.dtype, np.integer)):
        raise ActionError(f"action['points']: expected real numbers, got dtype {points.dtype}")
    if valid.dtype != np.bool_ and not (
        np.issubdtype(valid.dtype, np.number) and np.isin(valid, (0, 1)).all()
    ):
        raise ActionError(f"action['valid']: expected 0 or 1 per slot, got {np.unique(valid)[:5].tolist()}")
    valid = valid.astype(bool)
    out_of_range = np.flatnonzero(valid & ((ids < 0) | (ids > MAX_ID)))  # compared before the int64 cast
    if out_of_range.size:
        i = out_of_range[0]
        raise ActionError(f"action['ids'][{i}] = {ids[i]}: valid ids must be in [0, {MAX_ID}]")
    ids = ids.astype(np.int64)
    points = points.astype(np.float64)
    bad = np.flatnonzero(valid & ~np.isfinite(points).all(axis=1))
    if bad.size:
        raise ActionError(
            f"action['points'][{bad[0]}] = {points[bad[0]].tolist()}: NaN or inf in a valid slot"
        )
    far = np.flatnonzero(valid & (np.abs(points) > MAX_POINT_M).any(axis=1))
    if far.size:
        raise ActionError(
            f"action['points'][{far[0]}] = {points[far[0]].tolist()}: outside the action space's "
            f"+-{MAX_POINT_M:g} m in a valid slot"
        )
    kept, counts = np.unique(ids[valid], return_counts=True)
    if (counts > 1).any():
        dup = kept[counts > 1]
        raise ActionError(
            f"action['ids']: id {int(dup[0])} appears in {int(counts[counts > 1][0])} valid slots"
        )
    return Features(ids=ids, points=np.where(valid[:, None], points, 0.0), valid=valid)


def check_pose(action: object) -> np.ndarray:
    """Check a pose action ``tx ty tz qx qy qz qw``; return it as ``T_wc`` (4, 4) float64."""
    try:
        a = None if isinstance(action, Mapping) else np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (7,):
        got = type(action).__name__ if a is None else f"shape {a.shape}"
        raise ActionError(f"action: expected a pose (7,) tx ty tz qx qy qz qw, got {got}")
    if not np.isfinite(a).all():
        raise ActionError(f"action: NaN or inf in the pose {a.tolist()}")
    q = a[3:]
    if np.linalg.norm(q) < 1e-6:
        raise ActionError(f"action[3:7]: the quaternion {q.tolist()} has no direction (norm < 1e-6)")
    return make_pose(Rotation.from_quat(q / np.linalg.norm(q)).as_matrix(), a[:3])
