"""How far an agent's features stray from where they were first seen, carried by the true camera motion.

A feature sent at step ``k0`` as camera-frame point ``p0`` is, in a static world, the world point
``X = T_wc_gt(k0) p0`` for good; at a later step ``k`` it should appear where ``X`` projects with the
true pose. The distance in pixels between that projection and the projection of the agent's point
``p(k)`` is what the VO's rigid fit sees as error relative to a keyframe: it grows with 2D drift and
with depth that disagrees with the first sight, whatever the tracker. It is defined for any agent
from its actions and the true poses alone (an episode log has both); points on moving bodies count as
errors, as they do for the VO, and an id sent again after a gap is the same feature, as the VO takes it.
"""

from __future__ import annotations

import numpy as np

from etsim.errors import EtsimError
from etsim.geometry import invert_pose, project, transform_points


def first_sight_errors_px(
    ids: np.ndarray, points: np.ndarray, valid: np.ndarray, T_wc_gt: np.ndarray, K: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel errors of every valid feature at every step after its first (module docstring).

    ``ids`` (T, M) int, ``points`` (T, M, 3) camera-frame metres, ``valid`` (T, M) bool, ``T_wc_gt``
    (T, 4, 4), ``K`` (3, 3). Returns ``(steps (E,) int, errors (E,) px)``, one entry per observation in
    step order; observations whose point or truth lies behind the camera are skipped.
    """
    ids, points, valid = np.asarray(ids), np.asarray(points, np.float64), np.asarray(valid, bool)
    T_wc_gt = np.asarray(T_wc_gt, np.float64)
    T, M = ids.shape
    if points.shape != (T, M, 3) or valid.shape != (T, M) or T_wc_gt.shape != (T, 4, 4):
        raise EtsimError(
            f"first_sight_errors_px: need ids (T, M), points (T, M, 3), valid (T, M), T_wc_gt (T, 4, 4), "
            f"got {ids.shape}, {points.shape}, {valid.shape}, {T_wc_gt.shape}"
        )
    world: dict[int, np.ndarray] = {}
    steps, errors = [], []
    for k in range(T):
        step_ids, p = ids[k][valid[k]], points[k][valid[k]]
        seen = np.array([i in world for i in step_ids.tolist()], bool)
        if seen.any():
            X = np.stack([world[i] for i in step_ids[seen].tolist()])
            truth_uv, truth_z = project(K, transform_points(invert_pose(T_wc_gt[k]), X))
            uv, z = project(K, p[seen])
            front = (truth_z > 0) & (z > 0)
            errors.append(np.linalg.norm(truth_uv[front] - uv[front], axis=1))
            steps.append(np.full(int(front.sum()), k))
        for i, X in zip(step_ids[~seen].tolist(), transform_points(T_wc_gt[k], p[~seen]), strict=True):
            world[i] = X
    if not errors:
        return np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(steps).astype(np.int64), np.concatenate(errors)


def median_per_step(steps: np.ndarray, errors: np.ndarray, n_steps: int) -> np.ndarray:
    """(n_steps,) median error of each step's observations, NaN at steps without any."""
    out = np.full(n_steps, np.nan)
    if steps.size:
        bounds = np.flatnonzero(np.diff(steps)) + 1
        for chunk, values in zip(np.split(steps, bounds), np.split(errors, bounds), strict=True):
            out[chunk[0]] = np.median(values)
    return out
