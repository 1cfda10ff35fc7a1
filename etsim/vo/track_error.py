"""How far an agent's features stray from where they were first seen, carried by the true camera motion.

A feature sent at step ``k0`` as camera-frame point ``p0`` is, in a static world, the world point
``X = T_wc_gt(k0) p0`` for good; at a later step ``k`` it should appear where ``X`` projects with the
true pose. The distance in pixels between that projection and the projection of the agent's point
``p(k)`` is what the VO's rigid fit sees as error relative to a keyframe: it grows with 2D drift and
with depth that disagrees with the first sight, whatever the tracker. It is defined for any agent
from its actions and the true poses alone (an episode log has both); points on moving bodies count as
errors, as they do for the VO, and an id sent again after a gap is the same feature, as the VO takes it.
How fast that error changes over a keyframe's span (:func:`error_walk_px`) is what spoils a fit; the
oracle's pixel walk (``oracle:Wpx@Ss``) reproduces a tracker's from it.
"""

from __future__ import annotations

import numpy as np

from etsim.errors import EtsimError
from etsim.geometry import invert_pose, project, transform_points


def first_sight_offsets_px(
    ids: np.ndarray, points: np.ndarray, valid: np.ndarray, T_wc_gt: np.ndarray, K: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed pixel error of every valid feature at every step, its first sight included at zero.

    ``ids`` (T, M) int, ``points`` (T, M, 3) camera-frame metres, ``valid`` (T, M) bool, ``T_wc_gt``
    (T, 4, 4), ``K`` (3, 3). Returns ``(steps (E,) int, ids (E,) int, offsets (E, 2) px)``, the agent's
    pixel minus the truth's, one entry per observation in step order; later observations whose point or
    truth lies behind the camera are skipped.
    """
    ids, points, valid = np.asarray(ids), np.asarray(points, np.float64), np.asarray(valid, bool)
    T_wc_gt = np.asarray(T_wc_gt, np.float64)
    T, M = ids.shape
    if points.shape != (T, M, 3) or valid.shape != (T, M) or T_wc_gt.shape != (T, 4, 4):
        raise EtsimError(
            f"first_sight_offsets_px: need ids (T, M), points (T, M, 3), valid (T, M), T_wc_gt (T, 4, 4), "
            f"got {ids.shape}, {points.shape}, {valid.shape}, {T_wc_gt.shape}"
        )
    world: dict[int, np.ndarray] = {}
    steps, seen_ids, offsets = [], [], []
    for k in range(T):
        step_ids, p = ids[k][valid[k]], points[k][valid[k]]
        seen = np.array([i in world for i in step_ids.tolist()], bool)
        step_offsets, front = np.zeros((step_ids.size, 2)), np.ones(step_ids.size, bool)
        if seen.any():
            X = np.stack([world[i] for i in step_ids[seen].tolist()])
            truth_uv, truth_z = project(K, transform_points(invert_pose(T_wc_gt[k]), X))
            uv, z = project(K, p[seen])
            step_offsets[seen] = uv - truth_uv
            front[seen] = (truth_z > 0) & (z > 0)
        for i, X in zip(step_ids[~seen].tolist(), transform_points(T_wc_gt[k], p[~seen]), strict=True):
            world[i] = X
        steps.append(np.full(int(front.sum()), k))
        seen_ids.append(step_ids[front])
        offsets.append(step_offsets[front])
    if not steps:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 2))
    return (
        np.concatenate(steps).astype(np.int64),
        np.concatenate(seen_ids).astype(np.int64),
        np.concatenate(offsets),
    )


def first_sight_errors_px(
    ids: np.ndarray, points: np.ndarray, valid: np.ndarray, T_wc_gt: np.ndarray, K: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel errors of every valid feature at every step after its first (module docstring).

    Arguments as :func:`first_sight_offsets_px`. Returns ``(steps (E,) int, errors (E,) px)``, one entry
    per observation in step order.
    """
    return errors_after_first_sight(*first_sight_offsets_px(ids, points, valid, T_wc_gt, K))


def errors_after_first_sight(
    steps: np.ndarray, ids: np.ndarray, offsets: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(steps, errors px)`` of :func:`first_sight_offsets_px`'s entries but each id's first (its sight)."""
    later = np.ones(steps.size, bool)
    later[np.unique(ids, return_index=True)[1]] = False  # entries are in step order
    return steps[later], np.linalg.norm(offsets[later], axis=1)


def error_walk_px(steps: np.ndarray, ids: np.ndarray, offsets: np.ndarray, lag: int) -> float:
    """Per-axis RMS change of a feature's offset over ``lag`` steps (:func:`first_sight_offsets_px`'s output).

    Every pair of observations of one id exactly ``lag`` steps apart counts, the first sight at zero among
    them. A tracker whose error is a random walk of ``w`` px per axis over ``lag`` steps gives ``w``; the
    oracle's ``oracle:Wpx@Ss`` walk is that model. NaN when no id is seen ``lag`` steps apart.
    """
    if lag < 1:
        raise EtsimError(f"error_walk_px: lag must be >= 1 step, got {lag}")
    span = int(steps.max()) + lag + 1 if steps.size else 1
    keys = ids * span + steps
    order = np.argsort(keys, kind="stable")
    at = np.searchsorted(keys[order], keys + lag)
    found = at < keys.size
    found[found] = keys[order][at[found]] == (keys + lag)[found]
    if not found.any():
        return float("nan")
    change = offsets[order][at[found]] - offsets[found]
    return float(np.sqrt(np.mean(change**2)))


def median_per_step(steps: np.ndarray, errors: np.ndarray, n_steps: int) -> np.ndarray:
    """(n_steps,) median error of each step's observations, NaN at steps without any."""
    out = np.full(n_steps, np.nan)
    if steps.size:
        bounds = np.flatnonzero(np.diff(steps)) + 1
        for chunk, values in zip(np.split(steps, bounds), np.split(errors, bounds), strict=True):
            out[chunk[0]] = np.median(values)
    return out
