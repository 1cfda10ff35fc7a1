"""``EventVOEnv``: closed-loop event-camera visual odometry in a MuJoCo scene (Gymnasium 1.x).

One ``step`` is one tracking step (``1 / tracking_rate_hz``, 240 Hz by default). In between, the scene is
rendered at the adaptive rate and fed to the pixel model (:class:`etsim.events.stream.EventStream`); the
step's events become the 10-channel SBT-Max tensor. The agent answers each observation with its tracked
3D features (or its own pose); a VO backend (:class:`etsim.vo.odometry.FeatureOdometry`) turns them into
the estimated pose, from which the pilot (:mod:`etsim.envs.pilot`) steers the real rig, correcting the
estimated offset from the scene's path with a first-order lag (``pilot.correction_time_s``).

Observation (``H``, ``W`` = ``config.height``, ``config.width``; a Dict):

=================  ===================  ======================================================================
key                space                meaning
=================  ===================  ======================================================================
``events``         Box(0, 1, (10,H,W))  SBT-Max of the left camera's events of the step ``[t_{k-1}, t_k)``
                                        (channel ``2 b + p``; :func:`etsim.events.representations.sbt_max`);
                                        zeros at reset
``events_right``   Box(0, 1, (10,H,W))  the same for the right camera (stereo only)
``depth``          Box(0, 200, (H,W))   planar depth at ``t_k``, metres, float32 (mono+depth only): ground
                                        truth through ``config.depth_noise``; 0: no reading, >= 199.8 (the
                                        far plane, to depth-buffer precision): nothing hit
``ref_gray``       Box(0, 1, (H,W))     linear gray of the left camera at reset, the same all episode
=================  ===================  ======================================================================

Action: :mod:`etsim.envs.actions` (features, or a pose with ``action_mode="pose"``), with the checks made
and the outcome of a bad action. The action of step ``k`` holds the features of observation ``k``
(time ``t_k``), so the pose it gives is ``T_wc`` at ``t_k``; the pilot then moves the rig to ``t_{k+1}``.

Reward: minus the position-error growth of the estimate at ``t_k``: ``-(e_k - e_{k-1})``, ``e = ||p_est -
p_gt||`` (metres; the estimate starts at the true pose). Terminated when ``e_k`` exceeds
``termination.max_drift_m`` or the camera at ``t_{k+1}`` leaves the scene bounds (the box around the
reference path over the episode, grown by ``termination.bounds_margin_m``); truncated after
``episode_seconds``.

``info`` (every value a fresh object; reset gives the same keys for ``t_0``):
``t`` (time of the observation, s), ``pose_t`` (time of the poses below, ``t_k``), ``T_wc_gt`` and
``T_wc_est`` (4, 4), ``ate_rmse_m`` (SE(3)-aligned ATE of the poses so far), ``drift_m`` (``e_k``),
``drift_pct`` (``100 e_k`` / GT path length so far, 0 before the camera moved), ``path_length_m``,
``n_features`` (valid features given), ``n_common`` (also given at the previous step), ``n_inliers``,
``vo_ok`` (False: no fit, constant-velocity prediction), ``out_of_bounds``, ``renders`` (this step),
``n_events`` (left camera, this step) and the privileged ``oracle``: the ground-truth features of the
observation, ``{"ids" (M,) int64, "points" (M, 3) float32 camera-frame m, "valid" (M,) int8}``
(:mod:`etsim.envs.oracle`), a valid features action as it is.

``render_mode="rgb_array"``: the left camera's RGB at the observation's time with the last action's valid
features drawn (green). All randomness (sensor seeds, depth noise, oracle points, RANSAC) comes from
``np_random``: the same seed and actions give the same episode.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from etsim.envs.actions import Features, check_features, check_pose, feature_space, pose_space
from etsim.envs.config import EnvConfig, load_env_config
from etsim.envs.oracle import OracleFeatures
from etsim.envs.pilot import Pilot
from etsim.errors import ConfigError, EtsimError
from etsim.eval.trackers import Sensor
from etsim.events.config import load_event_config
from etsim.events.pixel_model import EventSimulator
from etsim.events.representations import sbt_max
from etsim.events.simulate import camera_seeds
from etsim.events.stream import EventStream
from etsim.events.types import EVENT_DTYPE, to_us
from etsim.geometry import project
from etsim.render.stream import FrameStream, tick_times
from etsim.scene import build_scene
from etsim.scene.build import FAR_M
from etsim.scene.library import DEFAULT_SCENE, resolve_scene
from etsim.scene.spec import SceneSpec
from etsim.vo.metrics import ate_rmse
from etsim.vo.odometry import FeatureOdometry

#: Temporal bins of the event tensor (two polarities each: 10 channels).
EVENT_BINS = 5


class EventVOEnv(gym.Env):
    """Event VO in a MuJoCo scene, mono+depth (default) or ``stereo=True``: see the module docstring.

    Args:
        scene: a bundled scene name, a scene ``.yaml`` or an MJCF ``.xml`` path, or a :class:`SceneSpec`;
            its camera takes the config's image size and this env's mono or stereo rig.
        config: an :class:`EnvConfig`, a dict of its keys, a YAML path, or None (the bundled default).
        stereo: a rectified stereo rig (``events_right``, no depth) instead of mono+depth.
        render_mode: None or ``"rgb_array"``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 240}

    def __init__(
        self,
        scene: str | Path | SceneSpec = DEFAULT_SCENE,
        config: EnvConfig | dict[str, Any] | str | Path | None = None,
        *,
        stereo: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode: {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.config = cfg = load_env_config(config)
        self.render_mode, self.stereo = render_mode, bool(stereo)
        self.metadata = {**self.metadata, "render_fps": cfg.tracking_rate_hz}
        spec = scene if isinstance(scene, SceneSpec) else resolve_scene(scene)
        camera = spec.camera.model_copy(
            update={"mode": "stereo" if stereo else "mono", "width": cfg.width, "height": cfg.height}
        )
        self.scene = build_scene(spec.model_copy(update={"camera": camera}))
        self.event_config = load_event_config(cfg.events)
        self.sensor = Sensor(self.scene.K, cfg.width, cfg.height, self.scene.baseline if stereo else None)
        self.observation_space = self._observation_space()
        self.action_space = feature_space(cfg.max_features) if cfg.action_mode == "features" else pose_space()
        self._times = tick_times(cfg.episode_seconds, cfg.tracking_rate_hz)  # (N + 1,) s
        reference = self.scene.trajectory.poses(self._times)[:, :3, 3]
        margin = cfg.termination.bounds_margin_m
        self.bounds = (reference.min(axis=0) - margin, reference.max(axis=0) + margin)  # world box, m
        moving = bool(self.scene.moving) or self.scene.has_free_bodies  # the render pacing needs body ids
        self._stream = FrameStream(self.scene, segmentation=moving)
        self._pilot = Pilot(self.scene.trajectory, cfg.pilot)
        self._oracle = OracleFeatures(cfg.max_features, cfg.oracle)
        self._ticks: EventStream | None = None
        #: The seed of this episode's VO RANSAC (drawn at reset from the episode's seed).
        self.odometry_seed = -1

    def _observation_space(self) -> spaces.Dict:
        """The Dict space of the module docstring."""
        H, W = self.config.height, self.config.width
        events = spaces.Box(0.0, 1.0, (2 * EVENT_BINS, H, W), np.float32)
        obs = {"events": events, "ref_gray": spaces.Box(0.0, 1.0, (H, W), np.float32)}
        if self.stereo:
            obs["events_right"] = events
        else:
            obs["depth"] = spaces.Box(0.0, FAR_M, (H, W), np.float32)
        return spaces.Dict(obs)

    # ------------------------------------------------------------------------------------------ reset

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode at t = 0 on the scene's trajectory; ``options`` are not used."""
        super().reset(seed=seed)
        cfg, sim = self.config, self._stream.sim
        sim.reset()
        n_cams = len(self.scene.camera_ids)
        seeds = camera_seeds(int(self.np_random.integers(2**31)), n_cams)
        sensors = [EventSimulator(cfg.height, cfg.width, self.event_config, seed=s) for s in seeds]
        r = cfg.render
        self._ticks = EventStream(
            self._stream, sensors, bound_px=r.bound_px, min_rate_hz=r.min_rate_hz, max_rate_hz=r.max_rate_hz
        )
        self._frame = self._ticks.start(0.0).frame
        self._ref_gray = np.clip(self._frame.left.gray, 0.0, 1.0)
        self._carry = [np.zeros(0, EVENT_DTYPE) for _ in range(n_cams)]  # events at or after a window's end
        self._k = 0
        n = len(self._times)
        self._gt, self._est = np.zeros((n, 4, 4)), np.zeros((n, 4, 4))
        self._gt[0] = self._est[0] = sim.camera_pose(0)
        self._path = np.zeros(n)  # GT path length up to each step, m
        self._drift = 0.0
        self.odometry_seed = int(self.np_random.integers(2**31))  # logged, so the VO can be replayed
        self._odometry = FeatureOdometry(self._gt[0], cfg.odometry, seed=self.odometry_seed)
        self._last_features: Features | None = None
        oracle = self._oracle.reset(self._frame, sim, self.np_random)
        empty = np.zeros((2 * EVENT_BINS, cfg.height, cfg.width), np.float32)
        obs = self._observation([empty] * n_cams)
        stats = {"n_features": 0, "n_common": 0, "n_inliers": 0, "vo_ok": True}
        return obs, self._info(0, stats, 0.0, False, renders=1, n_events=0, oracle=oracle)

    # ------------------------------------------------------------------------------------------- step

    def step(self, action: object) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Estimate the pose at ``t_k`` from ``action``, steer the rig to ``t_{k+1}``, observe there."""
        if self._ticks is None:
            raise EtsimError("EventVOEnv.step() called before reset()")
        k = self._k
        if k + 1 >= len(self._times):
            raise EtsimError("EventVOEnv.step(): the episode is over (truncated); call reset()")
        t0, t1 = float(self._times[k]), float(self._times[k + 1])
        T_est, stats = self._estimate(action)
        self._est[k] = T_est
        drift = float(np.linalg.norm(T_est[:3, 3] - self._gt[k][:3, 3]))
        reward, self._drift = self._drift - drift, drift
        ate = ate_rmse(self._gt[: k + 1], self._est[: k + 1])

        sim = self._stream.sim
        if self._pilot.closed_loop:
            sim.drive_rig(self._pilot.command(t0, t1, sim.rig_trajectory.pose(t0), T_est))
        ticks = list(self._ticks.until(t1))
        self._frame = ticks[-1].frame
        tensors, n_events = self._event_tensors(ticks, t0, t1)
        self._gt[k + 1] = sim.camera_pose(0)
        self._path[k + 1] = self._path[k] + np.linalg.norm(self._gt[k + 1][:3, 3] - self._gt[k][:3, 3])
        self._k = k + 1

        p = self._gt[k + 1][:3, 3]
        out = bool(np.any(p < self.bounds[0]) or np.any(p > self.bounds[1]))
        terminated = out or drift > self.config.termination.max_drift_m
        truncated = self._k + 1 == len(self._times)
        oracle = self._oracle.features(self._frame, sim, self.np_random)
        info = self._info(k, stats, ate, out, renders=len(ticks), n_events=n_events, oracle=oracle)
        return self._observation(tensors), float(reward), bool(terminated), bool(truncated), info

    def _estimate(self, action: object) -> tuple[np.ndarray, dict[str, Any]]:
        """The pose ``T_wc`` at ``t_k`` that ``action`` gives, and the VO numbers for ``info``."""
        if self.config.action_mode == "pose":
            return check_pose(action), {"n_features": 0, "n_common": 0, "n_inliers": 0, "vo_ok": True}
        features = check_features(action, self.config.max_features)
        self._last_features = features
        step = self._odometry.update(features.ids, features.points, features.valid)
        stats = {
            "n_features": int(features.valid.sum()),
            "n_common": int(step.n_common),
            "n_inliers": int(step.n_inliers),
            "vo_ok": bool(step.ok),
        }
        return step.T_wc, stats

    def _event_tensors(self, ticks: list, t0: float, t1: float) -> tuple[list[np.ndarray], int]:
        """Each camera's SBT-Max (10, H, W) of the events in ``[t0, t1)``, and the left camera's count."""
        t0_us, t1_us = to_us(t0), to_us(t1)
        H, W = self.config.height, self.config.width
        tensors, n_left = [], 0
        for cam in range(len(self._carry)):
            events = np.concatenate([self._carry[cam], *(tick.events[cam] for tick in ticks)])
            split = int(np.searchsorted(events["t"], t1_us, side="left"))
            self._carry[cam] = events[split:]
            tensors.append(sbt_max(events[:split], t0_us, t1_us, H, W, bins=EVENT_BINS))
            n_left = split if cam == 0 else n_left
        return tensors, n_left

    def _observation(self, tensors: list[np.ndarray]) -> dict[str, np.ndarray]:
        """The observation Dict from each camera's event tensor and the current frame."""
        obs = {"events": tensors[0], "ref_gray": self._ref_gray.copy()}
        if self.stereo:
            obs["events_right"] = tensors[1]
        else:
            obs["depth"] = self._depth_reading(self._frame.left.depth)
        return obs

    def _depth_reading(self, depth: np.ndarray) -> np.ndarray:
        """The depth sensor's reading (H, W) float32 of the true depth (``config.depth_noise``)."""
        noise = self.config.depth_noise
        z = np.clip(depth, 0.0, FAR_M).astype(np.float32)
        if noise.rel_sigma > 0:
            factor = 1.0 + noise.rel_sigma * self.np_random.standard_normal(z.shape, dtype=np.float32)
            z = np.clip(z * factor, 0.0, FAR_M)
        if noise.dropout > 0:
            z[self.np_random.random(z.shape) < noise.dropout] = 0.0
        return z

    def _info(
        self,
        k: int,
        stats: dict[str, Any],
        ate: float,
        out_of_bounds: bool,
        *,
        renders: int,
        n_events: int,
        oracle: dict[str, np.ndarray],
    ) -> dict[str, Any]:
        """The ``info`` dict of the module docstring for poses at step ``k``."""
        length = float(self._path[k])
        return {
            "t": float(self._times[self._k]),
            "pose_t": float(self._times[k]),
            "T_wc_gt": self._gt[k].copy(),
            "T_wc_est": self._est[k].copy(),
            "ate_rmse_m": float(ate),
            "drift_m": self._drift,
            "drift_pct": 100.0 * self._drift / length if length > 0 else 0.0,
            "path_length_m": length,
            **stats,
            "out_of_bounds": out_of_bounds,
            "renders": int(renders),
            "n_events": int(n_events),
            "oracle": oracle,
        }

    # ------------------------------------------------------------------------------------ render, close

    def render(self) -> np.ndarray | None:
        """The left camera's RGB (H, W, 3) uint8 with the last action's valid features (``rgb_array``)."""
        if self.render_mode is None:
            gym.logger.warn(
                "EventVOEnv.render() without a render_mode: make the env with render_mode='rgb_array'"
            )
            return None
        if self._ticks is None:
            raise EtsimError("EventVOEnv.render() called before reset()")
        image = self._frame.left.rgb.copy()
        f = self._last_features
        if f is not None and f.valid.any():
            P = f.points[f.valid]
            uv, z = project(self.scene.K, P)
            for u, v in uv[z > 0]:
                if 0 <= u < image.shape[1] and 0 <= v < image.shape[0]:
                    cv2.circle(image, (round(u), round(v)), 2, (0, 255, 0), 1, cv2.LINE_AA)
        return image

    def close(self) -> None:
        """Release the GL context (safe to call twice)."""
        self._stream.close()
