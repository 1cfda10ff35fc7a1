"""Rerun recordings of an EventVO episode or a dataset sequence, on the sim-time timeline.

Written to an ``.rrd`` file (atomically: a finished recording or none), sent to a live viewer that
:func:`open_recording` spawns, or both. Entities (world z up, as MuJoCo; cameras in the OpenCV frame):

- ``world/camera_gt`` (true pose) with ``image`` (pinhole) holding ``rgb``, ``depth`` (a depth image,
  drawn as a point cloud in 3D), ``features`` (the agent's features, projected) and ``gt_features``;
  ``world/camera_est`` (estimated pose, a frustum); ``world/path_gt`` and ``world/path_est`` (whole
  paths); ``world/features`` (the agent's points placed by the estimated pose) and ``world/gt_features``
  (ground truth, by the true pose);
- ``events`` (ON blue, OFF red on white), ``reference`` (the reset / first gray frame);
- ``metrics/*``: drift (m and % of the path so far), ATE so far, features and inliers per step, and
  the median first-sight error of the step's features (:mod:`etsim.vo.track_error`).

Timelines: ``sim_time`` (seconds) and ``step``. A feature keeps its colour for its id
(:func:`etsim.viz.contact_sheet.ids_to_bgr`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import rerun as rr

from etsim.data.scene_file import SceneFile
from etsim.envs.evaluation import EpisodeLog
from etsim.errors import EtsimError
from etsim.events.representations import event_frame
from etsim.events.types import to_us
from etsim.files import atomic_path
from etsim.geometry import invert_pose, project, transform_points
from etsim.render.frame import display_gray
from etsim.viz.contact_sheet import ids_to_bgr
from etsim.vo.track_error import first_sight_errors_px, median_per_step

APPLICATION_ID = "etsim"
_GT_RGB = (60, 200, 60)
_EST_RGB = (230, 40, 40)
#: JPEG quality of the scene images (depth is kept as float16 metres, events as PNG).
JPEG_QUALITY = 90
#: Image plane distance of the drawn camera frusta, metres.
_FRUSTUM_M = 0.15


@contextlib.contextmanager
def open_recording(
    name: str, path: str | Path | None = None, *, spawn: bool = False
) -> Iterator[rr.RecordingStream]:
    """A recording stream named ``name`` to the file ``path`` and/or a spawned live viewer."""
    if path is None and not spawn:
        raise EtsimError(f"recording {name!r}: give a file (--out FILE.rrd) or --spawn")
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=name)
    with contextlib.ExitStack() as stack:
        sinks = []
        if path is not None:
            tmp = stack.enter_context(atomic_path(path, suffix=".rrd"))
            sinks.append(rr.FileSink(str(tmp)))
        if spawn:
            rr.spawn(connect=False)
            sinks.append(rr.GrpcSink())
        rec.set_sinks(*sinks)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        yield rec
        rec.flush()
        rec.disconnect()


def _rgb(bgr: tuple[int, int, int] | np.ndarray) -> np.ndarray:
    """BGR colour(s) as RGB."""
    return np.asarray(bgr)[..., ::-1]


def _png(rgb: np.ndarray) -> rr.EncodedImage:
    """An RGB image as a lossless PNG blob (event pictures: mostly white, they shrink ~50x)."""
    ok, data = cv2.imencode(".png", rgb[..., ::-1])
    if not ok:
        raise EtsimError("OpenCV could not encode a PNG for the recording")
    return rr.EncodedImage(contents=data.tobytes(), media_type="image/png")


def event_rgb(count: np.ndarray) -> np.ndarray:
    """The signed event count (H, W) as an RGB image: white, blue where ON wins, red where OFF wins."""
    image = np.full((*count.shape, 3), 255, np.uint8)
    image[count > 0] = (0, 0, 255)
    image[count < 0] = (255, 0, 0)
    return image


def _static_scene(
    rec: rr.RecordingStream, K: np.ndarray, width: int, height: int, ref_gray: np.ndarray
) -> None:
    """The pinhole of both cameras and the reference frame (static)."""
    for camera in ("world/camera_gt", "world/camera_est"):
        rec.log(
            f"{camera}/image",
            rr.Pinhole(
                image_from_camera=K,
                resolution=[width, height],
                camera_xyz=rr.ViewCoordinates.RDF,
                image_plane_distance=_FRUSTUM_M,
            ),
            static=True,
        )
    rec.log("reference", rr.Image(display_gray(ref_gray)), static=True)


def _pose(rec: rr.RecordingStream, entity: str, T_wc: np.ndarray) -> None:
    """Place a camera entity at ``T_wc``."""
    rec.log(entity, rr.Transform3D(translation=T_wc[:3, 3], mat3x3=T_wc[:3, :3]))


def _features(
    rec: rr.RecordingStream, name: str, ids: np.ndarray, points: np.ndarray, T_wc: np.ndarray, K: np.ndarray
) -> None:
    """Camera-frame points (N, 3) with ids: in 2D on the true camera's image and in 3D placed by ``T_wc``."""
    colours = _rgb(ids_to_bgr(ids))
    uv, z = project(K, points) if len(points) else (np.zeros((0, 2)), np.zeros(0))
    front = z > 0
    rec.log(f"world/camera_gt/image/{name}", rr.Points2D(uv[front], colors=colours[front], radii=1.5))
    rec.log(f"world/{name}", rr.Points3D(transform_points(T_wc, points), colors=colours, radii=0.01))


def record_episode(rec: rr.RecordingStream, log: EpisodeLog) -> None:
    """Log an EventVO episode (module docstring) into ``rec``."""
    _static_scene(rec, log.K, log.width, log.height, log.ref_gray)
    rec.log(
        "world/path_gt", rr.LineStrips3D([log.T_wc_gt[:, :3, 3]], colors=[_GT_RGB], radii=0.003), static=True
    )
    rec.log(
        "world/path_est",
        rr.LineStrips3D([log.T_wc_est[:, :3, 3]], colors=[_EST_RGB], radii=0.003),
        static=True,
    )
    image_of = {int(k): i for i, k in enumerate(log.image_steps)}
    length = np.concatenate(
        [[0.0], np.cumsum(np.linalg.norm(np.diff(log.T_wc_gt[:, :3, 3], axis=0), axis=1))]
    )
    feature_error = median_per_step(
        *first_sight_errors_px(log.features_ids, log.features_points, log.features_valid, log.T_wc_gt, log.K),
        len(log.t),
    )
    for k, t in enumerate(log.t):
        rec.set_time("sim_time", duration=float(t))
        rec.set_time("step", sequence=k)
        _pose(rec, "world/camera_gt", log.T_wc_gt[k])
        _pose(rec, "world/camera_est", log.T_wc_est[k])
        valid = log.features_valid[k]
        _features(
            rec, "features", log.features_ids[k][valid], log.features_points[k][valid], log.T_wc_est[k], log.K
        )
        gt = log.oracle_valid[k]
        _features(rec, "gt_features", log.oracle_ids[k][gt], log.oracle_points[k][gt], log.T_wc_gt[k], log.K)
        rec.log("metrics/drift_m", rr.Scalars(float(log.drift_m[k])))
        drift_pct = 100.0 * log.drift_m[k] / length[k] if length[k] > 0 else 0.0
        rec.log("metrics/drift_pct", rr.Scalars(float(drift_pct)))
        rec.log("metrics/ate_rmse_m", rr.Scalars(float(log.ate_rmse_m[k])))
        rec.log("metrics/n_features", rr.Scalars(float(log.n_features[k])))
        rec.log("metrics/n_inliers", rr.Scalars(float(log.n_inliers[k])))
        if np.isfinite(feature_error[k]):
            rec.log("metrics/feature_error_px", rr.Scalars(float(feature_error[k])))
        if k in image_of:
            i = image_of[k]
            rec.log("world/camera_gt/image/rgb", rr.Image(log.rgb[i]).compress(jpeg_quality=JPEG_QUALITY))
            rec.log("events", _png(event_rgb(log.event_count[i])))
            if len(log.depth):
                rec.log("world/camera_gt/image/depth", rr.DepthImage(log.depth[i], meter=1.0))


def record_sequence(rec: rr.RecordingStream, scene: SceneFile, key: str) -> None:
    """Log one dataset sequence: the true camera, depth, the step's events and the GT tracks in 2D and 3D."""
    seq = scene.sequence(key)
    T_wc = invert_pose(seq["extrinsics"])
    K, t = seq["intrinsics"][0], seq["timestamps"]
    _static_scene(rec, K, scene.width, scene.height, seq["ref_gray"])
    rec.log("world/path_gt", rr.LineStrips3D([T_wc[:, :3, 3]], colors=[_GT_RGB], radii=0.003), static=True)
    ids = np.arange(seq["trajs_2d"].shape[1])
    t_us = to_us(t)
    edges = (
        np.concatenate([[2 * t_us[0] - t_us[1]], t_us]) if len(t) > 1 else np.array([t_us[0] - 1, t_us[0]])
    )
    with scene.events("left") as events:
        for k in range(len(t)):
            rec.set_time("sim_time", duration=float(t[k]))
            rec.set_time("step", sequence=k)
            _pose(rec, "world/camera_gt", T_wc[k])
            visible = seq["visibs"][k].astype(bool)
            colours = _rgb(ids_to_bgr(ids[visible]))
            rec.log(
                "world/camera_gt/image/gt_features",
                rr.Points2D(seq["trajs_2d"][k][visible], colors=colours, radii=1.5),
            )
            rec.log("world/gt_features", rr.Points3D(seq["trajs_3d"][k][visible], colors=colours, radii=0.01))
            rec.log(
                "world/camera_gt/image/depth", rr.DepthImage(seq["depths"][k].astype(np.float16), meter=1.0)
            )
            window = events.window(int(edges[k]), int(edges[k + 1]))
            rec.log("events", _png(event_rgb(event_frame(window, scene.height, scene.width))))
            rec.log("metrics/n_visible", rr.Scalars(float(visible.sum())))


def write_episode_recording(
    log: EpisodeLog, path: str | Path | None = None, *, spawn: bool = False
) -> Path | None:
    """Record an episode to ``path`` (``.rrd``) and/or a spawned viewer; return the path."""
    with open_recording(f"{log.agent}/{log.episode}", path, spawn=spawn) as rec:
        record_episode(rec, log)
    return None if path is None else Path(path)


def write_sequence_recording(
    scene_path: str | Path, key: str, path: str | Path | None = None, *, name: str = "", spawn: bool = False
) -> Path | None:
    """Record sequence ``key`` of the scene file ``scene_path`` to ``path`` and/or a spawned viewer."""
    with SceneFile(Path(scene_path)) as scene, open_recording(name or key, path, spawn=spawn) as rec:
        record_sequence(rec, scene, key)
    return None if path is None else Path(path)
