"""Rigid and similarity alignment of 3D point sets: Umeyama's closed form and a rigid RANSAC around it.

Umeyama is written with numpy's SVD because it yields rotation, scale and the rank test from one
decomposition (scipy's ``Rotation.align_vectors`` gives the rotation only); OpenCV has no rigid 3D RANSAC
(``estimateAffine3D`` fits a 12-parameter affine map), so the RANSAC loop is here, batched over samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from etsim.errors import EtsimError
from etsim.vo.checks import as_points

#: Most refits on the inliers before the inlier set is taken as settled.
MAX_REFITS = 5

#: A point set is degenerate (collinear or a single point) when its second singular value, after
#: centring, is at most this fraction of its first: the rotation about the line is then undetermined.
DEGENERATE_REL_TOL = 1e-6


def _fit_batch(P: np.ndarray, Q: np.ndarray, with_scale: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Umeyama on a batch: ``P, Q`` (B, N, 3) -> ``R`` (B, 3, 3), ``t`` (B, 3), ``s`` (B,); Q ≈ s R P + t."""
    mp, mq = P.mean(axis=1), Q.mean(axis=1)  # (B, 3)
    Pc, Qc = P - mp[:, None], Q - mq[:, None]  # (B, N, 3)
    C = np.swapaxes(Qc, 1, 2) @ Pc / P.shape[1]  # (B, 3, 3) cross-covariance mean((q - mq)(p - mp)^T)
    U, D, Vt = np.linalg.svd(C)
    S = np.ones((P.shape[0], 3))
    S[np.linalg.det(U) * np.linalg.det(Vt) < 0, 2] = -1.0  # Kabsch: a reflection becomes a rotation
    R = (U * S[:, None, :]) @ Vt
    s = np.ones(P.shape[0])
    if with_scale:
        var_p = (Pc**2).sum(axis=(1, 2)) / P.shape[1]
        spread = var_p > 0  # a single repeated point: every scale fits equally, keep 1
        s[spread] = (D * S).sum(axis=1)[spread] / var_p[spread]
    t = mq - s[:, None] * (R @ mp[:, :, None])[:, :, 0]
    return R, t, s


def is_degenerate(P: np.ndarray) -> bool:
    """True if points (N, 3) cannot fix a rigid motion: fewer than 3 of them, or all on one line."""
    if P.shape[0] < 3:
        return True
    sv = np.linalg.svd(P - P.mean(axis=0), compute_uv=False)
    return bool(sv[1] <= DEGENERATE_REL_TOL * sv[0])


def umeyama(P: np.ndarray, Q: np.ndarray, with_scale: bool = False) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares ``(R (3, 3), t (3,), s)`` with ``Q ≈ s R P + t`` for matched points ``P, Q`` (N, 3).

    Umeyama (PAMI 1991) as in evo's ``geometry.umeyama_alignment`` (x = P, y = Q): SVD of the
    cross-covariance, the last singular direction flipped when ``det(U) det(V) < 0`` so ``R`` is a proper
    rotation, ``s = tr(D S) / var(P)`` if ``with_scale`` else 1. Unlike evo it does not refuse degenerate
    (collinear) input: it returns one of the equally good minimisers, which is all that alignment before
    ATE needs; callers that need a unique motion test :func:`is_degenerate` first.
    """
    P, Q = as_points(P, "umeyama: P"), as_points(Q, "umeyama: Q")
    if P.shape != Q.shape or P.shape[0] == 0:
        raise EtsimError(f"umeyama: P and Q must be matched non-empty (N, 3) arrays, got {P.shape} {Q.shape}")
    R, t, s = _fit_batch(P[None], Q[None], with_scale)
    return R[0], t[0], float(s[0])


@dataclass(frozen=True)
class RigidFit:
    """Result of :func:`ransac_rigid`: ``Q ≈ R P + t`` on the ``inliers`` (N,) mask; ``ok`` False = no fit.

    When ``ok`` is False, ``R`` is the identity, ``t`` zero and ``inliers`` all False.
    """

    R: np.ndarray
    t: np.ndarray
    inliers: np.ndarray
    ok: bool

    @property
    def n_inliers(self) -> int:
        """Number of points within the threshold of the fitted motion."""
        return int(self.inliers.sum())


def _distinct_triples(rng: np.random.Generator, n: int, k: int) -> np.ndarray:
    """``k`` uniformly random triples of distinct indices in ``[0, n)``, (k, 3), without a Python loop."""
    a = rng.integers(0, n, k)
    b = rng.integers(0, n - 1, k)
    b += b >= a
    c = rng.integers(0, n - 2, k)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    c += c >= lo
    c += c >= hi
    return np.stack([a, b, c], axis=1)


def _residuals(P: np.ndarray, Q: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Distances ``||Q - (R P + t)||`` of every point under each of B motions: (B, N)."""
    diff = Q - (P @ np.swapaxes(R, 1, 2) + t[:, None])  # (B, N, 3)
    return np.sqrt((diff * diff).sum(axis=2))


def _msac_cost(residuals: np.ndarray, threshold_m: float) -> np.ndarray:
    """MSAC score per motion, lower is better: squared residuals (B, N) truncated at the threshold, summed."""
    return (np.minimum(residuals, threshold_m) ** 2).sum(axis=1)


def ransac_rigid(
    P: np.ndarray,
    Q: np.ndarray,
    rng: np.random.Generator,
    threshold_m: float,
    iterations: int,
    min_inliers: int,
) -> RigidFit:
    """Robust rigid motion ``Q ≈ R P + t`` for matched points ``P, Q`` (N, 3) in metres.

    RANSAC with minimal 3-point samples (degenerate, collinear samples skipped), scored by MSAC (the sum
    of squared residuals truncated at ``threshold_m``; the lowest wins, first on ties, so among samples
    with the same inliers the most accurate one is kept), then Umeyama is refit on the inliers (points
    within ``threshold_m``) while that lowers the MSAC score and changes the set, at most
    ``MAX_REFITS`` times; the score test keeps a refit from sliding to a compromise between the static
    scene and a moving body. ``ok`` is False, never an exception, when the input is degenerate (fewer
    than ``max(3, min_inliers)`` points, collinear) or the final fit has fewer than ``min_inliers``
    inliers or collinear ones. Draws from ``rng`` in a fixed pattern: same generator state, same result.
    """
    P, Q = as_points(P, "ransac_rigid: P"), as_points(Q, "ransac_rigid: Q")
    if P.shape != Q.shape:
        raise EtsimError(f"ransac_rigid: P and Q must be matched (N, 3) arrays, got {P.shape}, {Q.shape}")
    if not threshold_m > 0 or iterations < 1 or min_inliers < 3:
        raise EtsimError(
            f"ransac_rigid: need threshold_m > 0, iterations >= 1, min_inliers >= 3, got "
            f"{threshold_m}, {iterations}, {min_inliers}"
        )
    n = P.shape[0]
    failed = RigidFit(np.eye(3), np.zeros(3), np.zeros(n, dtype=bool), False)
    if n < min_inliers or is_degenerate(P):
        return failed
    idx = _distinct_triples(rng, n, iterations)
    Ps, Qs = P[idx], Q[idx]  # (iterations, 3, 3)
    sv = np.linalg.svd(Ps - Ps.mean(axis=1, keepdims=True), compute_uv=False)
    usable = sv[:, 1] > DEGENERATE_REL_TOL * sv[:, 0]
    if not usable.any():
        return failed
    R, t, _ = _fit_batch(Ps[usable], Qs[usable], with_scale=False)
    costs = _msac_cost(_residuals(P, Q, R, t), threshold_m)
    best = int(np.argmin(costs))
    R_best, t_best, cost_best = R[best], t[best], costs[best]
    inliers = _residuals(P, Q, R_best[None], t_best[None])[0] < threshold_m  # always those of R_best, t_best
    for _ in range(MAX_REFITS):
        if inliers.sum() < min_inliers or is_degenerate(P[inliers]):
            break
        R_fit, t_fit, _ = umeyama(P[inliers], Q[inliers])
        residuals = _residuals(P, Q, R_fit[None], t_fit[None])
        cost = _msac_cost(residuals, threshold_m)[0]
        if cost >= cost_best:
            break
        R_best, t_best, cost_best = R_fit, t_fit, cost
        refit = residuals[0] < threshold_m
        if np.array_equal(refit, inliers):
            break
        inliers = refit
    if inliers.sum() < min_inliers or is_degenerate(P[inliers]):
        return failed
    return RigidFit(R_best, t_best, inliers, True)
