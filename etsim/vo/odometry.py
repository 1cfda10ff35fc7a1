"""Odometry from tracked 3D features: match ids with a reference step, fit the rigid motion robustly, compose.

The camera-frame points of a static scene seen at a reference step (the keyframe) and now satisfy
``xyz_key = T_key_cur @ xyz_cur``; RANSAC + Umeyama on the features common to both gives ``T_key_cur``,
and ``T_wc_cur = T_wc_key @ T_key_cur``. Features on moving bodies break that relation and are rejected
as outliers once they have moved more than ``threshold_m`` since the keyframe. With ``keyframe_steps=1``
this is plain frame-to-frame odometry (``xyz_prev = T_prev_cur @ xyz_cur``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from pydantic import Field
from scipy.spatial.transform import Rotation

from etsim.config import StrictModel
from etsim.errors import EtsimError
from etsim.geometry import invert_pose, make_pose, pose_root
from etsim.vo.alignment import ransac_rigid
from etsim.vo.checks import as_poses, bad_indices


class OdometryConfig(StrictModel):
    """Settings of :class:`FeatureOdometry`, sized for room-scale scenes tracked at 240 Hz.

    - ``threshold_m`` 0.02: the inlier distance between a feature's keyframe position and its current
      one moved by the fitted motion; 2-3x the noise expected at room scale: one pixel of track error at
      3 m depth with the default DAVIS346 camera (fovy 60°, fy ≈ 225 px) moves a point 1.3 cm, 1 % depth
      noise at 2 m moves it 2 cm, GT depth is good to 0.1 mm.
    - ``iterations`` 100: ``log(1 - p) / log(1 - w³)`` gives p = 0.9987 of drawing one all-inlier
      sample when only w = 40 % of the features are inliers; batched, they cost well under a millisecond.
    - ``min_inliers`` 8: fewer inliers than this make the step fall back to constant velocity; with three
      to seven points one bad track dominates the fit.
    - ``keyframe_steps`` 48 (0.2 s): the reference is renewed after this many steps. At 240 Hz a body
      moving at v shifts only v/240 per step (4 mm at 1 m/s), far inside ``threshold_m``, so
      frame-to-frame fits (1) keep slow movers as inliers and their bias adds up every step (30 % drift
      with a quarter of the features on a 1 m/s body, in the tests' room); against a 48-step-old
      keyframe anything faster than 0.1 m/s is an outlier, and per-step noise adds up once per keyframe
      instead of once per step. In 0.2 s a rig at 1 m/s and 90°/s moves 0.2 m and 18°, well within
      a 60° view.
    - ``keyframe_min_overlap`` 0.5: the reference is also renewed when fewer than this fraction of its
      features are inliers now (features left the view or were lost), before the fit runs short.
    - ``velocity_steps`` 12 (50 ms): the constant-velocity fallback is the motion from the oldest fitted
      pose of the last ``velocity_steps`` steps to the newest, per step. Over one step the two fits'
      errors become the velocity whole, and every predicted step repeats them; over ``n`` steps 1/n of
      them, at the cost of lagging an acceleration by about ``n/2`` steps (docs/experiments.md). An
      agent whose fits never fail (the oracle) never runs the fallback.
    """

    threshold_m: float = Field(0.02, gt=0)
    iterations: int = Field(100, ge=1)
    min_inliers: int = Field(8, ge=3)
    keyframe_steps: int = Field(48, ge=1)
    keyframe_min_overlap: float = Field(0.5, ge=0, le=1)
    velocity_steps: int = Field(12, ge=1)


@dataclass(frozen=True)
class OdometryStep:
    """What one :meth:`FeatureOdometry.update` produced.

    ``T_wc`` (4, 4) is the estimated camera-to-world pose; ``n_common`` the valid features also seen at
    the reference step (the previous one when ``keyframe_steps=1``), ``n_inliers`` those consistent
    with the fitted motion; ``ok`` False means the fit failed and ``T_wc`` is the constant-velocity
    prediction.
    """

    T_wc: np.ndarray
    n_common: int
    n_inliers: int
    ok: bool


@dataclass(frozen=True)
class OdometryState:
    """Everything :class:`FeatureOdometry` carries between steps (inspectable, copyable, comparable).

    ``T_wc`` (4, 4) is the latest estimate and ``T_prev_cur`` (4, 4) the per-step motion of the
    constant-velocity fallback: the motion between two fitted steps, spread evenly over the steps
    between them. ``fits`` holds ``(steps ago, T_wc)`` of the fitted steps it may span, oldest first:
    those of the last ``velocity_steps`` steps, and always the newest. The
    reference step (keyframe) has pose ``key_T_wc``, valid features
    ``key_ids`` (K,) sorted and ``key_xyz`` (K, 3) in its camera frame (None before the first update),
    and was taken ``key_age`` steps ago.
    """

    T_wc: np.ndarray
    T_prev_cur: np.ndarray
    key_T_wc: np.ndarray
    key_ids: np.ndarray | None
    key_xyz: np.ndarray | None
    key_age: int
    fits: tuple[tuple[int, np.ndarray], ...]


#: Where feature errors come from, first in every message.
_WHERE = "FeatureOdometry.update"


def _check_features(ids: object, xyz_cam: object, valid: object) -> tuple[np.ndarray, np.ndarray]:
    """Validate one step's features; return the valid ones as ``(ids (K,) sorted, xyz (K, 3))``."""
    ids, xyz, valid = np.asarray(ids), np.asarray(xyz_cam), np.asarray(valid)
    if ids.ndim != 1 or not np.issubdtype(ids.dtype, np.integer):
        raise EtsimError(f"{_WHERE}: ids must be a 1-D integer array, got {ids.dtype} {ids.shape}")
    m = ids.shape[0]
    if valid.shape != (m,) or valid.dtype != np.bool_:
        raise EtsimError(
            f"{_WHERE}: valid must be a bool array of shape ({m},) like ids, got {valid.dtype} {valid.shape}"
        )
    if xyz.shape != (m, 3) or not np.issubdtype(xyz.dtype, np.number) or np.iscomplexobj(xyz):
        raise EtsimError(
            f"{_WHERE}: xyz_cam must be a real array of shape ({m}, 3) like ids, got {xyz.dtype} {xyz.shape}"
        )
    xyz = xyz.astype(np.float64)
    bad = valid & ~np.isfinite(xyz).all(axis=1)
    if bad.any():
        raise EtsimError(f"{_WHERE}: NaN or inf in xyz_cam at valid slots {bad_indices(bad)}")
    order = np.argsort(ids[valid], kind="stable")
    kept_ids, kept_xyz = ids[valid][order].astype(np.int64), xyz[valid][order]
    dup = np.flatnonzero(np.diff(kept_ids) == 0)
    if dup.size:
        raise EtsimError(f"{_WHERE}: duplicate valid ids {sorted(set(kept_ids[dup].tolist()))[:5]}")
    return kept_ids, kept_xyz


class FeatureOdometry:
    """Streaming VO backend: feed each step's tracked camera-frame features, get the estimated pose.

    The first :meth:`update` only stores its features and returns ``T_wc0`` (ok=True, n_common=0): it is
    the step whose pose is given. Every later update fits the motion from the reference step (the
    keyframe, see :class:`OdometryConfig`; with ``keyframe_steps=1`` the previous step) to this one and
    composes it with the reference's pose. When fewer than ``min_inliers`` features agree (no features,
    no common ids, a degenerate or failed fit) it repeats the per-step motion (constant velocity: the
    motion between two fitted poses, the last and the oldest within ``velocity_steps`` or else the one
    before, divided evenly among the steps between them, so a fit after a gap does not put the gap's
    prediction error into one step's velocity; identity before any fit),
    reports ok=False and makes this step the reference, unless the step had
    no valid feature at all: then the reference stays, so that the next step with features is fitted
    against it (a tracker that skips steps, or one that sends nothing until its first refinement, costs
    only the prediction of those steps), or none in common with the reference: then the reference stays
    and takes them in, placed at the predicted pose, so that the next fit has both its own features and
    these (a tracker's new queries, sent alone at the step they start, reach the reference with one
    prediction's error instead of becoming the reference alone, which the next step's older features
    would then fail against), unless the reference would then hold more than ``keyframe_steps`` steps
    of that many features: then they become it, so that an agent that never sends an id twice keeps a
    bounded reference. Updates are assumed equally spaced in time (one tracking step).
    """

    def __init__(
        self, T_wc0: np.ndarray, config: OdometryConfig | None = None, seed: int | np.random.Generator = 0
    ) -> None:
        self.config = config if config is not None else OdometryConfig()
        self.rng = np.random.default_rng(seed)
        T0 = as_poses(np.asarray(T_wc0)[None], "FeatureOdometry: T_wc0")[0].copy()
        self.state = OdometryState(
            T_wc=T0,
            T_prev_cur=np.eye(4),
            key_T_wc=T0,
            key_ids=None,
            key_xyz=None,
            key_age=0,
            fits=((0, T0),),
        )

    def update(self, ids: np.ndarray, xyz_cam: np.ndarray, valid: np.ndarray) -> OdometryStep:
        """Take this step's features ``ids`` (M,), ``xyz_cam`` (M, 3) metres, ``valid`` (M,); return the step.

        Invalid slots are ignored whatever they hold. Raises :class:`EtsimError` for wrong shapes or
        dtypes, NaN/inf points in valid slots, or an id repeated among valid slots.
        """
        cur_ids, cur_xyz = _check_features(ids, xyz_cam, valid)
        s, cfg = self.state, self.config
        if s.key_ids is None:
            self.state = replace(s, key_ids=cur_ids, key_xyz=cur_xyz)
            return OdometryStep(s.T_wc.copy(), 0, 0, True)
        fits = _aged(s.fits, cfg.velocity_steps)
        if cur_ids.size == 0:  # nothing to fit or to refer to: predict, keep the reference
            T_wc = _rigid(s.T_wc @ s.T_prev_cur)
            self.state = replace(s, T_wc=T_wc, key_age=s.key_age + 1, fits=fits)
            return OdometryStep(T_wc.copy(), 0, 0, False)
        _, i_key, i_cur = np.intersect1d(s.key_ids, cur_ids, assume_unique=True, return_indices=True)
        if i_cur.size == 0:  # only new features: predict, and place them into the reference there
            T_wc = _rigid(s.T_wc @ s.T_prev_cur)
            if s.key_ids.size + cur_ids.size > cfg.keyframe_steps * cur_ids.size:  # full: they become it
                self.state = OdometryState(T_wc, s.T_prev_cur, T_wc, cur_ids, cur_xyz, 0, fits)
                return OdometryStep(T_wc.copy(), 0, 0, False)
            T_key_cur = invert_pose(s.key_T_wc) @ T_wc
            key_ids = np.concatenate([s.key_ids, cur_ids])
            key_xyz = np.concatenate([s.key_xyz, cur_xyz @ T_key_cur[:3, :3].T + T_key_cur[:3, 3]])
            order = np.argsort(key_ids, kind="stable")
            self.state = replace(
                s, T_wc=T_wc, key_ids=key_ids[order], key_xyz=key_xyz[order], key_age=s.key_age + 1, fits=fits
            )
            return OdometryStep(T_wc.copy(), 0, 0, False)
        fit = ransac_rigid(
            cur_xyz[i_cur], s.key_xyz[i_key], self.rng, cfg.threshold_m, cfg.iterations, cfg.min_inliers
        )
        if fit.ok:  # the velocity spans fitted steps only, never a predicted one
            T_wc = _rigid(s.key_T_wc @ make_pose(fit.R, fit.t))
            age, T_old = fits[0]
            velocity = _rigid(pose_root(invert_pose(T_old) @ T_wc, age))
            fits = (*fits, (0, T_wc))  # the next update's _aged drops what falls out of the span
        else:
            T_wc, velocity = _rigid(s.T_wc @ s.T_prev_cur), s.T_prev_cur
        age = s.key_age + 1
        if (
            not fit.ok
            or age >= cfg.keyframe_steps
            or fit.n_inliers < cfg.keyframe_min_overlap * s.key_ids.size
        ):
            self.state = OdometryState(T_wc, velocity, T_wc, cur_ids, cur_xyz, 0, fits)
        else:
            self.state = replace(s, T_wc=T_wc, T_prev_cur=velocity, key_age=age, fits=fits)
        return OdometryStep(T_wc.copy(), int(i_cur.size), fit.n_inliers, fit.ok)


def _aged(fits: tuple[tuple[int, np.ndarray], ...], span: int) -> tuple[tuple[int, np.ndarray], ...]:
    """``fits`` one step older: those at most ``span`` steps ago, or else the newest alone."""
    older = tuple((age + 1, T) for age, T in fits)
    return tuple(f for f in older if f[0] <= span) or older[-1:]


def _rigid(T: np.ndarray) -> np.ndarray:
    """``T`` with its rotation block replaced by the nearest rotation matrix (scipy).

    Composing poses in float64 lets rounding leave R slightly non-orthogonal; repeated constant-velocity
    predictions would amplify it step after step, so every stored pose is projected back onto SO(3).
    """
    out = T.copy()
    out[:3, :3] = Rotation.from_matrix(T[:3, :3]).as_matrix()
    return out
