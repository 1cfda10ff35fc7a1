"""The E-TraMamba agent: the streaming learned tracker on corner queries, with re-detection of lost features.

The tracker is :class:`etsim.eval.learned.LearnedTracker` (sliding windows of ``w`` steps, stride ``w/2``)
with a checkpoint's model, mono+depth or stereo as the env. It takes event arrays, so each observation's
SBT-Max tensor goes through :func:`~etsim.events.representations.events_from_sbt` (the tracker's own
``sbt_max`` of them is the observation again).

Features live in *groups*, one tracker instance per set of queries started together. The first group's
queries are Shi-Tomasi corners of the reset gray frame, its model reference. A feature is lost for good
(its id retires) when it leaves the image, its 3D point is unusable, or, once refined, its confidence
falls under ``min_confidence``; a group with no feature left is dropped. When fewer than
``redetect_below`` of ``n_queries`` are alive, a new group starts on corners away from the alive
features, with new ids, at the first tracker step a whole number of window strides (``w/2``) after
every running group's start, so that all groups' windows end on the same steps. Its model reference
(the query patches) is the present as the agent knows it: the reset frame's log intensity plus the
signed events since, through a high-pass complementary filter (Scheerlinck et al., ACCV 2018) that
forgets the ghosts of counts SBT-Max lost; the env gives no later gray frame. At most ``max_groups``
run: a new group beyond that takes over the alive features of the smallest one (same ids) and that one
stops.

A feature is sent as valid at its group's first step (the query itself, 3D from the depth map or the
stereo match) and at the steps where one of its group's windows ends (:attr:`LearnedTracker.fresh`): the
model's own estimates. Beside other groups, a group sends its windows' ends only where they share them
(not its warm-up windows'): the VO fits each step's features against its keyframe's, and a step of one
group's refined features alone would fail against a keyframe of another's, become the reference at the
predicted pose, and the groups would then fail in turn. A new group's queries (those it detected, not
those it took over) are sent at its first step, one tracker step after a shared window end, alone: they
share no id with the VO's keyframe, which takes them in at the predicted pose
(:class:`~etsim.vo.odometry.FeatureOdometry`), so the next shared end fits the old and the new features
together instead of the few old ones the keyframe knows. Between window ends the tracker holds
extrapolations, ``w/2`` steps of motion ahead of the evidence, and until the first refinement only the
queries' positions, which would tell the VO that nothing moved; the VO predicts those steps and fits the
next window's estimates against its keyframe. A mono+depth feature's depth is the step's depth map at the
refined pixel and a stereo feature's the NCC match of the step's event images there
(``depth_from="sensor"``), which is far closer than the model's own depth estimate. A stereo tracker
needs events to match the queries, so the first group starts at the first step, not at reset.

The tracker steps once per ``stride`` env steps, on the SBT-Max of those observations merged
(:func:`~etsim.events.representations.merge_sbt_max`, observation by observation; how training's
``time_strides: [1, 2]`` shows the model a faster camera); the env steps between send no feature. Under
the pilot's smooth correction the features move well under the training motion per env step, and the
model follows steps under about 1.5 px short, so a tracker step spans several env steps, and the model's
windows run that much less often.

The bundled scenes' features move 0.05-0.94 px per env step, so no fixed stride serves them all. By
default (``stride=None``) the stride adapts: 8 from reset, then at each window end all groups share,
``round(1.5 px / v)`` within 4..8 (:data:`STRIDE_RANGE`, :data:`TARGET_STEP_PX`), with ``v`` the median
speed of the features alive at this and the previous shared end, from the model's own estimates. A
change applies from the next tracker step on, so a window may hold steps of two lengths: the tracker
extrapolates its new steps by their times (``etsim.train.windows.extrapolate_half``), not their index.
The measurements behind these choices are in docs/experiments.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np
import torch

from agents.base import Agent, features_action
from agents.detection import corners, free_mask
from etsim.errors import EtsimError
from etsim.eval.learned import BlockPool, LearnedTracker
from etsim.eval.trackers import Sensor, TrackStep
from etsim.events.config import load_event_config
from etsim.events.pixel_model import linlog
from etsim.events.representations import accumulate_sbt_max, events_from_sbt
from etsim.events.types import EVENT_DTYPE, to_us
from etsim.models.etramamba import ETraMamba
from etsim.render.frame import display_gray
from etsim.train.checkpoint import load_model

#: The shipped small models (mono+depth, stereo) of the checkout and the training configs that make them.
CHECKPOINT_DIR = Path(__file__).resolve().parents[1] / "checkpoints"
DEFAULT_CHECKPOINTS = {
    False: CHECKPOINT_DIR / "small_mono" / "model.pt",
    True: CHECKPOINT_DIR / "small_stereo" / "model.pt",
}
TRAIN_CONFIGS = {False: "small_mono", True: "small_stereo_from_mono"}
#: Features the agent tracks by default (the paper tracks 20 points per sequence): enough for the VO's
#: 8-inlier minimum after losses, and no more, since more did not lower the drift in every scene
#: (docs/experiments.md).
DEFAULT_QUERIES = 32
#: The best fixed number of env steps per tracker step in `office` (module docstring), the adaptive stride's
#: least (docs/experiments.md, the closed-loop agent).
DEFAULT_STRIDE = 4
#: The adaptive stride's bounds (``stride=None``, the default): the least is :data:`DEFAULT_STRIDE`, what
#: `office` needs; the most the best fixed stride on `tabletop`, whose features move slowest.
STRIDE_RANGE = (DEFAULT_STRIDE, 8)
#: The image motion (px) per tracker step that the adaptive stride aims at: where the model's steps stop
#: coming out short (its per-step gain is 0.79-0.86 below 1.5 px, 0.99-1.00 above).
TARGET_STEP_PX = 1.5
#: Re-detect when fewer than this share of the queries are alive: at 1/2 the new group's first window end
#: comes when the old one has fewer features left in common with the VO's keyframe than the fit needs.
DEFAULT_REDETECT_BELOW = 0.75
#: Where the agent's features take their depth from (``ETraMambaAgent(depth_from=...)``).
DEPTH_FROM = ("sensor", "model")


def default_checkpoint(stereo: bool) -> Path:
    """The shipped small checkpoint for a mono+depth or stereo env; an error naming it and its training."""
    path = DEFAULT_CHECKPOINTS[bool(stereo)]
    if not path.is_file():
        name = TRAIN_CONFIGS[bool(stereo)]
        raise EtsimError(
            f"{path}: no shipped E-TraMamba checkpoint; train it with `etsim train --config {name}` "
            f"(writes out/train/{name}/model.pt; copy it to {path}) or pass --checkpoint"
        )
    return path


def check_drives(path: Path | str, mode: str, stereo: bool) -> None:
    """Refuse checkpoint ``path``, a ``mode`` model, for a stereo (or mono+depth) env, naming both."""
    if (mode == "stereo") != stereo:
        raise EtsimError(f"{path}: a {mode} model cannot drive a {'stereo' if stereo else 'mono+depth'} env")


class EventImage:
    """Linear gray of the present from a gray frame and the events since: a high-pass complementary filter.

    Per pixel, the log intensity ``L`` (the pixel model's lin-log) starts at the frame's and, per step of
    ``dt`` seconds, ``L <- m + (L - m) exp(-cutoff dt) + c_on n_on - c_off n_off`` with ``n_on``, ``n_off``
    the pixel's ON and OFF cells of the step's SBT-Max tensor and ``m`` the frame's mean ``L``. Without
    the decay (``cutoff`` 0) it is direct integration, whose errors (events SBT-Max merged, threshold
    mismatch, noise) pile up as ghosts of the first frame.
    """

    def __init__(self, gray: np.ndarray, contrast: tuple[float, float], cutoff_rad_s: float, knee_dn: float):
        self.contrast, self.cutoff_rad_s, self.knee_dn = contrast, cutoff_rad_s, knee_dn
        gray64 = torch.from_numpy(np.clip(gray, 0.0, 1.0).astype(np.float64))
        self._log = linlog(gray64, knee_dn).numpy()
        self._mean = float(self._log.mean())

    def update(self, tensor: np.ndarray, dt: float) -> None:
        """Add one step's SBT-Max tensor (2 B, H, W) covering ``dt`` seconds."""
        decay = math.exp(-self.cutoff_rad_s * dt)
        _integrate(self._log, np.ascontiguousarray(tensor), self._mean, decay, *self.contrast)

    def gray(self) -> np.ndarray:
        """The current estimate as linear gray (H, W) float32 in [0, 1] (lin-log inverted)."""
        knee_log = math.log(self.knee_dn)
        dn = np.where(
            self._log > knee_log, np.exp(np.minimum(self._log, 50.0)), self._log * self.knee_dn / knee_log
        )
        return np.clip(dn / 255.0, 0.0, 1.0).astype(np.float32)


@numba.njit(cache=True, parallel=True)
def _integrate(
    log: np.ndarray, tensor: np.ndarray, mean: float, decay: float, c_on: float, c_off: float
) -> None:
    """:meth:`EventImage.update` in place, rows in parallel (numpy's took 0.8 ms a step at 346 x 260)."""
    channels, H, W = tensor.shape
    for y in numba.prange(H):
        on = np.zeros(W, np.int64)
        off = np.zeros(W, np.int64)
        for c in range(channels):
            counts = on if c % 2 else off  # SBT-Max interleaves OFF (even) and ON (odd) bins
            row = tensor[c, y]
            for x in range(W):
                counts[x] += row[x] != 0
        out = log[y]
        for x in range(W):
            out[x] = mean + (out[x] - mean) * decay + c_on * on[x] - c_off * off[x]


@dataclass
class _Group:
    """One tracker instance and its features: ids, which are alive, steps since its queries, last state."""

    tracker: LearnedTracker
    ids: np.ndarray  # (n,) int64
    alive: np.ndarray  # (n,) bool
    state: TrackStep
    steps: int = 0
    #: Ids from this one on were detected for this group; lower ones it took over from a stopped group.
    new_from: int = 0
    #: At the last window end all groups shared: the alive ids, their positions and the env step.
    mark: tuple[np.ndarray, np.ndarray, int] | None = None

    @property
    def refined(self) -> bool:
        """Whether the tracker's first window has run (:attr:`LearnedTracker.refined`)."""
        return self.tracker.refined


class ETraMambaAgent(Agent):
    """E-TraMamba on Shi-Tomasi queries with re-detection (module docstring); mono+depth or stereo.

    Args:
        checkpoint: a model file of ``etsim train``; None: the shipped small one for the env's mode.
        max_features: the env's feature slots M.
        n_queries: features tracked at most (at most ``max_features``); the model's cost grows with it
            (:data:`DEFAULT_QUERIES`).
        redetect_below: re-detect when fewer than this share of ``n_queries`` are alive.
        min_confidence: a refined feature under this confidence is lost.
        min_distance_px: least distance between two features (corner detection).
        border_px: features start this far inside the image and are lost closer than ``1`` px to its edge.
        max_groups: tracker instances at most. Each runs its own windows (plus warm-up windows at its
            start), so a second one costs most of a first. With 1, a re-detection restarts the
            one tracker on the survivors and new corners, and until its first refinement (without warm-up
            windows ``w/2 - 1`` steps) no feature is valid; with 2 the older group's features cover those.
        max_depth_m: a feature farther than this is unusable.
        depth_from: a feature's depth: ``"sensor"`` (the depth map at the refined pixel, mono+depth; the
            stereo match there, stereo) or ``"model"`` (the model's estimate); see
            :class:`~etsim.eval.learned.LearnedTracker`.
        send_extrapolated: also send the extrapolated steps between windows (module docstring).
        stride: env steps per tracker step (module docstring): the tracker steps on the SBT-Max of
            ``stride`` observations merged, the steps between send no feature. None (the default):
            adaptive, from ``stride_range[1]`` at reset, then at each window end all groups share
            ``round(target_step_px / v)`` within ``stride_range``, ``v`` the median image speed (px per
            env step) of the features alive at this and the previous shared window end.
        stride_range: the adaptive stride's least and most (:data:`STRIDE_RANGE`).
        target_step_px: the image motion per tracker step the adaptive stride aims at.
        events: the event preset (or config path) whose nominal thresholds the event image assumes.
        cutoff_rad_s: the event image's high-pass cutoff.
        device: torch device of the model.
    """

    name = "etramamba"

    def __init__(
        self,
        checkpoint: str | Path | None = None,
        *,
        max_features: int = 64,
        n_queries: int = DEFAULT_QUERIES,
        redetect_below: float = DEFAULT_REDETECT_BELOW,
        min_confidence: float = 0.3,
        min_distance_px: float = 5.0,
        border_px: int = 8,
        max_groups: int = 2,
        max_depth_m: float = 50.0,
        depth_from: str = "sensor",
        send_extrapolated: bool = False,
        stride: int | None = None,
        stride_range: tuple[int, int] = STRIDE_RANGE,
        target_step_px: float = TARGET_STEP_PX,
        events: str = "default",
        cutoff_rad_s: float = 10.0,
        device: str = "cpu",
    ) -> None:
        n_queries = min(n_queries, max_features)
        if not (1 <= n_queries <= max_features) or not 0 <= redetect_below <= 1 or max_groups < 1:
            raise EtsimError(
                f"ETraMambaAgent: need 1 <= n_queries <= max_features, 0 <= redetect_below <= 1 and "
                f"max_groups >= 1, got n_queries={n_queries}, max_features={max_features}, "
                f"redetect_below={redetect_below}, max_groups={max_groups}"
            )
        if not 0 <= min_confidence < 1 or min_distance_px <= 0 or border_px < 0 or max_depth_m <= 0:
            raise EtsimError(
                f"ETraMambaAgent: need 0 <= min_confidence < 1, min_distance_px > 0, border_px >= 0 and "
                f"max_depth_m > 0, got {min_confidence}, {min_distance_px}, {border_px}, {max_depth_m}"
            )
        if stride is not None and (isinstance(stride, bool) or not isinstance(stride, int) or stride < 1):
            raise EtsimError(f"ETraMambaAgent: stride must be a positive integer or None, got {stride!r}")
        bounds = tuple(stride_range) if isinstance(stride_range, tuple | list) else ()
        if len(bounds) != 2 or not all(type(b) is int for b in bounds) or not 1 <= bounds[0] <= bounds[1]:
            raise EtsimError(
                f"ETraMambaAgent: stride_range must be two integers 1 <= lo <= hi, got {stride_range!r}"
            )
        lo, hi = bounds
        if (
            isinstance(target_step_px, bool)
            or not isinstance(target_step_px, int | float)
            or not target_step_px > 0
        ):
            raise EtsimError(f"ETraMambaAgent: target_step_px must be > 0, got {target_step_px!r}")
        if depth_from not in DEPTH_FROM:
            raise EtsimError(f"ETraMambaAgent: depth_from must be one of {DEPTH_FROM}, got {depth_from!r}")
        self.checkpoint = None if checkpoint is None else Path(checkpoint)
        self.max_features, self.n_queries, self.redetect_below = max_features, n_queries, redetect_below
        self.min_confidence, self.min_distance_px, self.border_px = min_confidence, min_distance_px, border_px
        self.max_groups, self.max_depth_m, self.device = max_groups, max_depth_m, device
        self.depth_from, self.send_extrapolated, self.stride = depth_from, send_extrapolated, stride
        self.stride_range, self.target_step_px = (lo, hi), float(target_step_px)
        #: The env steps of the tracker step being merged (``stride``, or the adaptive one's current).
        self.current_stride = stride or hi
        sensor_cfg = load_event_config(events)
        self._contrast = (sensor_cfg.pos_thres, sensor_cfg.neg_thres)
        self._knee_dn, self.cutoff_rad_s = sensor_cfg.linlog_knee_dn, cutoff_rad_s
        self._models: dict[Path, ETraMamba] = {}
        self._blocks = BlockPool()  # the trackers' step buffers, reused as groups come and go
        self._groups: list[_Group] = []
        #: Re-detections of the episode so far (new groups after the first), for logs and tests.
        self.redetections = 0

    # -- episode ----------------------------------------------------------------------------------

    def _model(self, stereo: bool) -> ETraMamba:
        """The checkpoint's model (loaded once), checked against the env's mode."""
        path = self.checkpoint or default_checkpoint(stereo)
        if path not in self._models:
            self._models[path] = load_model(path, self.device)[0]
        model = self._models[path]
        check_drives(path, model.cfg.mode, stereo)
        return model

    def reset(self, obs: dict[str, np.ndarray], info: dict[str, Any], sensor: Sensor) -> None:
        """Detect corners of the reset frame; start their tracker now (mono+depth) or at the first step."""
        self._sensor, self._t = sensor, float(info["t"])
        self._t_obs, self._parts, self._merging = self._t, 0, (None, None)
        self.current_stride, self._env_steps = self.stride or self.stride_range[1], 0
        self._stereo = sensor.baseline is not None
        self._net = self._model(self._stereo)
        self._image = EventImage(obs["ref_gray"], self._contrast, self.cutoff_rad_s, self._knee_dn)
        self._drop(self._groups)
        self._next_id, self.redetections = 1, 0
        mask = free_mask(obs["ref_gray"].shape, np.zeros((0, 2)), 0, self.border_px)
        xy = corners(display_gray(obs["ref_gray"]), self.n_queries, self.min_distance_px, mask)
        if not len(xy):
            raise EtsimError("ETraMambaAgent: the reference frame has no corners to track")
        self._queries = (xy, obs["ref_gray"].astype(np.float32))
        if not self._stereo:
            empty = np.zeros(0, EVENT_DTYPE)
            self._start(*self._queries, self._new_ids(len(xy)), depth=obs["depth"], events=empty, right=None)
            self._queries = None
        self._fresh = True

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> dict[str, np.ndarray]:
        """Track into this observation (starting, dropping and re-detecting groups); the features action."""
        if self._fresh:
            self._fresh = False
            return self._action()
        t = float(info["t"])
        self._image.update(obs["events"], t - self._t_obs)
        self._t_obs = t
        self._env_steps += 1
        if (merged := self._merge(obs)) is None:
            return self._action(tracked=False)
        left, right_sbt = merged
        t0_us, t1_us = to_us(self._t), to_us(t)
        depth = obs.get("depth")
        self._t = t
        for group in self._groups:  # the trackers take the (merged) SBT-Max as it is
            group.state = group.tracker.step(left, t, depth=depth, events_right=right_sbt)
            group.steps += 1
            group.alive &= self._kept(group)
        self._drop([g for g in self._groups if not g.alive.any()])
        if self.stride is None and self._groups and self._shared_window_end():
            self._adapt_stride()
        starting = self._queries is not None  # stereo: the first group starts with the first events
        in_phase = all(g.refined and g.steps % g.tracker.stride == 0 for g in self._groups)
        if starting or (self._alive() < self.redetect_below * self.n_queries and in_phase):
            events = events_from_sbt(left, t0_us, t1_us)  # a new tracker's init wants raw events
            right = events_from_sbt(right_sbt, t0_us, t1_us) if self._stereo else None
            if starting:
                self._start(*self._queries, self._new_ids(len(self._queries[0])), depth, events, right)
                self._queries = None
            else:
                self._redetect(depth, events, right)
        return self._action()

    # -- internals --------------------------------------------------------------------------------

    def _merge(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray | None] | None:
        """Merge the observation's SBT-Max tensors into the tracker step's; its pair once ``stride`` are in.

        Each tracker step gets new arrays (the tracker keeps them until its window runs), as the env
        makes new ones each step (stride 1 passes them on as they are).
        """
        pair = (obs["events"], obs.get("events_right"))
        stride = self.current_stride
        if stride == 1:
            return pair
        if self._parts == 0:
            self._merging = tuple(None if x is None else np.zeros(x.shape, np.float32) for x in pair)
        for out, x in zip(self._merging, pair, strict=True):
            if out is not None:
                accumulate_sbt_max(out, x, self._parts, stride)
        self._parts = (self._parts + 1) % stride
        return self._merging if self._parts == 0 else None

    @staticmethod
    def _window_end(group: _Group) -> bool:
        """Whether the group's tracker step just now ended one of the windows all groups share."""
        return group.tracker.fresh and (group.steps + 1) % group.tracker.stride == 0

    def _shared_window_end(self) -> bool:
        """Whether every group is refined and at a window end now, so their estimates are fresh together."""
        return all(g.refined and self._window_end(g) for g in self._groups)

    def _adapt_stride(self) -> None:
        """The adaptive stride at a shared window end: each group's features' speed since the last one."""
        speeds = []
        for g in self._groups:
            ids, xy = g.ids[g.alive], g.state.xy[g.alive]
            if g.mark is not None:
                before, xy_before, step = g.mark
                _, now, then = np.intersect1d(ids, before, assume_unique=True, return_indices=True)
                speeds.append(np.linalg.norm(xy[now] - xy_before[then], axis=1) / (self._env_steps - step))
            g.mark = (ids, xy.copy(), self._env_steps)
        speed = np.concatenate([np.zeros(0), *speeds])
        if len(speed):
            lo, hi = self.stride_range
            wanted = self.target_step_px / max(float(np.median(speed)), 1e-9)
            self.current_stride = int(np.clip(round(wanted), lo, hi))

    def _drop(self, groups: list[_Group]) -> None:
        """Stop these groups: their trackers end, their step buffers go back to the pool."""
        for g in groups:
            g.tracker.close()
        self._groups = [g for g in self._groups if all(g is not d for d in groups)]

    def _new_ids(self, n: int) -> np.ndarray:
        """``n`` ids never used in this episode."""
        ids = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        return ids

    def _start(
        self,
        xy: np.ndarray,
        ref: np.ndarray,
        ids: np.ndarray,
        depth: np.ndarray | None,
        events: np.ndarray,
        right: np.ndarray | None,
        new_from: int = 0,
    ) -> None:
        """A new group tracking ``xy`` (ids ``ids``) from now, with ``ref`` as its model reference.

        ``new_from``: the ids from this one on were detected now (0: all); lower ones were taken over.
        """
        source = "model" if self.depth_from == "model" else "match" if self._stereo else "map"
        tracker = LearnedTracker(self._net, device=self.device, depth_from=source, pool=self._blocks)
        state = tracker.init(xy, ref, self._t, self._sensor, depth=depth, events=events, events_right=right)
        group = _Group(tracker, ids, np.ones(len(ids), bool), state, new_from=new_from)
        group.alive &= self._kept(group)
        self._groups.append(group)

    def _usable(self, state: TrackStep) -> np.ndarray:
        """(N,) bool: a finite 3D point in front of the camera and closer than ``max_depth_m``."""
        finite = np.isfinite(state.xyz_cam).all(axis=1)
        z = np.where(finite, state.xyz_cam[:, 2], 0.0)
        return finite & (z > 0) & (z < self.max_depth_m)

    def _kept(self, group: _Group) -> np.ndarray:
        """(N,) bool: the group's features not lost at its current state (module docstring)."""
        s, xy = self._sensor, group.state.xy
        inside = np.isfinite(xy).all(axis=1)
        xy = np.where(inside[:, None], xy, -1.0)
        inside &= (xy[:, 0] >= 1) & (xy[:, 0] <= s.width - 2) & (xy[:, 1] >= 1) & (xy[:, 1] <= s.height - 2)
        confident = group.state.confidence >= self.min_confidence if group.refined else True
        return inside & confident & self._usable(group.state)

    def _alive(self) -> int:
        """Features alive over all groups."""
        return int(sum(g.alive.sum() for g in self._groups))

    def _redetect(self, depth: np.ndarray | None, events: np.ndarray, right: np.ndarray | None) -> None:
        """Start a group on new corners of the event image (taking over the smallest group when full)."""
        taken = np.concatenate([np.zeros((0, 2))] + [g.state.xy[g.alive] for g in self._groups])
        gray = self._image.gray()
        mask = free_mask(gray.shape, taken, self.min_distance_px, self.border_px)
        new = corners(display_gray(gray), self.n_queries - len(taken), self.min_distance_px, mask)
        if not len(new):
            return
        xy, ids = new, self._new_ids(len(new))
        new_from = int(ids[0])
        while len(self._groups) >= self.max_groups:
            smallest = min(range(len(self._groups)), key=lambda i: int(self._groups[i].alive.sum()))
            g = self._groups[smallest]
            self._drop([g])
            xy, ids = np.concatenate([g.state.xy[g.alive], xy]), np.concatenate([g.ids[g.alive], ids])
        self._start(xy, gray, ids, depth, events, right, new_from)
        self.redetections += 1

    def _action(self, tracked: bool = True) -> dict[str, np.ndarray]:
        """The features action: every alive feature, valid at its group's first step and its windows' ends.

        Beside other groups a group's features are valid only at the window ends all share (module doc).
        ``tracked`` False (an env step between tracker steps): none is valid, their estimates are older.
        """
        ids, xyz, valid = [np.zeros(0, np.int64)], [np.zeros((0, 3))], [np.zeros(0, bool)]
        solo = len(self._groups) == 1
        for g in self._groups:
            ids.append(g.ids[g.alive])
            xyz.append(g.state.xyz_cam[g.alive])
            beat = self._window_end(g)
            own = beat or (solo and (g.steps == 0 or g.tracker.fresh))
            sendable = tracked and (own or (self.send_extrapolated and g.refined))
            queries = tracked and g.steps == 0 and not solo  # a new group's detections, beside others
            valid.append(
                (np.full(int(g.alive.sum()), sendable) | (queries & (g.ids[g.alive] >= g.new_from)))
                & self._usable(g.state)[g.alive]
            )
        return features_action(
            np.concatenate(ids), np.concatenate(xyz), np.concatenate(valid), self.max_features
        )
