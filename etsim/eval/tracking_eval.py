"""Run trackers over a dataset split and score them: predictions on disk, per-sequence and mean metrics.

``results.json`` schema: ``{"methods": {NAME: {"mean": {...}, "sequences": {SEQ_ID: {...}}}}, "split":
..., "dataset": ..., "streaming": bool, "comparisons": {BASELINE: {NAME: {METRIC: paired difference}}},
"motion_px_per_step": {SEQ_ID: px}, "models": {NAME: model config + "parameters"}}``; each ``{...}``
maps metric names (:mod:`etsim.eval.metrics`) to floats, 3D ones only for methods that give 3D;
``comparisons`` pairs each ``--compare-to`` baseline with the other methods, scenes resampled
(:mod:`etsim.eval.comparison`); ``motion_px_per_step`` is each sequence's :func:`image_motion`;
``models`` describes the learned methods. Predictions: ``predictions/<method>/<scene>/<key>.txt`` rows
``id t x y`` (floats, as the DeepEvT / ETAP scripts read them) and ``.npz`` beside them with ``xy``,
``confidence`` and, where measured, ``xyz_cam``, ``depth``, ``disparity``. ``sequences/<scene>/<key>.json``
keeps each finished sequence's scores with its settings' digest: a killed run resumes at the others,
in this process, in worker processes or on Ray (:func:`evaluate_sequence`, :mod:`etsim.tasks`).

A 3D estimate a tracker could not make at a step (NaN: no stereo match, no depth) is scored as its last
measured one for that point, or, before any, as the point's 2D position at the median measured depth
of that step: a tracker is judged on what it would report, not excused for a missing value.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from etsim.data.manifest import load_manifest
from etsim.data.scene_file import SceneFile, file_checksum
from etsim.errors import ConfigError, EtsimError
from etsim.eval.baselines import BASELINES
from etsim.eval.comparison import compare_methods, scene_of
from etsim.eval.learned import LearnedTracker
from etsim.eval.metrics import mean_over_sequences, metrics_2d, metrics_3d, rows_from_tracks
from etsim.eval.trackers import PointTracker, Sensor, run_tracker
from etsim.events.types import to_us
from etsim.files import atomic_path, write_text_atomic
from etsim.geometry import backproject, transform_points
from etsim.models.etramamba import ETraMamba, count_parameters
from etsim.tasks import run_tasks
from etsim.train.checkpoint import load_model

#: Method families that need a trained checkpoint; each checkpoint becomes ``<family>+depth`` (a mono+depth
#: model) or ``<family>+stereo``, the family named by its backbone.
LEARNED = {"mamba": "etramamba", "transformer": "transformer"}
#: A learned family asked for as ``<family>:map`` or ``<family>:match`` takes its 3D from the sensor at the
#: model's pixels (:class:`~etsim.eval.learned.LearnedTracker`'s ``depth_from``): the mode it needs.
SENSOR_3D = {"map": "mono_depth", "match": "stereo"}


@dataclass(frozen=True)
class SequenceInputs:
    """One sequence as a tracker and the metrics see it."""

    id: str
    timestamps: np.ndarray  # (T,)
    ref_gray: np.ndarray  # (H, W)
    depths: np.ndarray  # (T, H, W)
    events: list[np.ndarray]  # T windows [t_{k-1}, t_k)
    events_right: list[np.ndarray] | None
    sensor: Sensor
    gt_xy: np.ndarray  # (T, N, 2)
    gt_xyz_cam: np.ndarray  # (T, N, 3)


def learned_method_name(model: ETraMamba) -> str:
    """``etramamba+depth``, ``etramamba+stereo``, ``transformer+depth`` ... from a model's config."""
    return f"{LEARNED[model.cfg.backbone]}+{'stereo' if model.cfg.stereo else 'depth'}"


def checkpoint_label(path: Path) -> str:
    """A checkpoint's name in ablation tables: its run directory for ``.../<run>/model.pt``, else the stem."""
    path = Path(path)
    return path.parent.name if path.name == "model.pt" else path.stem


def resolve_methods(
    methods: list[str], checkpoints: list[Path], ablation: bool = False
) -> dict[str, Callable[[], PointTracker]]:
    """Constructors by method name: the baselines asked for, and every checkpoint's tracker.

    A learned family in ``methods`` (``etramamba``, ``transformer``) selects the checkpoints of that
    backbone, with the model's own 3D; ``<family>:map`` its mono+depth ones and ``<family>:match`` its
    stereo ones with the sensor's 3D at their pixels (:data:`SENSOR_3D`), named ``etramamba+depth:map``
    and ``etramamba+stereo:match``. Asking for one without a checkpoint of it is an error that says
    what to pass, and so is a checkpoint no method runs. With ``ablation`` every checkpoint is a method
    of its own, ``<family>+<mode>@<label>`` (:func:`checkpoint_label`), whatever ``methods`` says about
    learned families.
    """
    out: dict[str, Callable[[], PointTracker]] = {}
    models = {}
    for path in checkpoints:
        model, _ = load_model(path)
        name = learned_method_name(model)
        if ablation:
            name = f"{name}@{checkpoint_label(path)}"
            out[name] = functools.partial(LearnedTracker, model, name)
        if name in models:
            raise ConfigError(
                f"checkpoints {models[name][0]} and {path} are both {name}; pass one of each kind"
            )
        models[name] = (path, model)
    used: set[str] = set()
    for name in methods:
        family, _, source = name.partition(":")
        if family in LEARNED.values() and source in ("", *SENSOR_3D):
            if ablation:
                continue
            mode = SENSOR_3D.get(source)
            chosen = {
                m: pm
                for m, pm in models.items()
                if m.split("+")[0] == family and mode in (None, pm[1].cfg.mode)
            }
            if not chosen:
                kind = f"{mode} " if mode else ""
                raise ConfigError(f"method {name!r} needs --checkpoint with a trained {kind}{family} model")
            used.update(chosen)
            for method, (_, model) in chosen.items():
                label = f"{method}:{source}" if source else method
                out[label] = functools.partial(LearnedTracker, model, label, depth_from=source or "model")
        elif name in BASELINES:
            out[name] = BASELINES[name]
        else:
            learned = [f"{f}{':' + src if src else ''}" for f in LEARNED.values() for src in ("", *SENSOR_3D)]
            known = ", ".join([*BASELINES, *learned])
            raise ConfigError(f"unknown method {name!r}; available: {known}")
    unused = [(path, name) for name, (path, _) in models.items() if name not in used and not ablation]
    if unused:
        path, name = unused[0]
        family = name.split("+")[0]
        raise ConfigError(
            f"--checkpoint {path}: no method runs it (a {name} model); add {family} to --methods"
        )
    return out


def load_sequence(root: Path, entry: dict) -> SequenceInputs:
    """Read one manifest sequence entry: its arrays and its per-step event windows (both cameras)."""
    with SceneFile(Path(root) / entry["file"]) as f:
        a = f.sequence(entry["id"].split("/", 1)[1])
        t_us = to_us(a["timestamps"])
        edges = np.concatenate([[2 * t_us[0] - t_us[1]], t_us])  # the first window is one step long

        def windows(camera: str) -> list[np.ndarray]:
            with f.events(camera) as ev:
                return [ev.window(int(t0), int(t1)) for t0, t1 in itertools.pairwise(edges)]

        events = windows("left")
        right = windows("right") if f.stereo else None
        sensor = Sensor(
            K=a["intrinsics"][0],
            width=f.width,
            height=f.height,
            baseline=float(a["baseline"]) if f.stereo else None,
        )
    gt_cam = np.stack([transform_points(E, X) for E, X in zip(a["extrinsics"], a["trajs_3d"], strict=True)])
    return SequenceInputs(
        id=entry["id"],
        timestamps=a["timestamps"],
        ref_gray=a["ref_gray"],
        depths=a["depths"],
        events=events,
        events_right=right,
        sensor=sensor,
        gt_xy=a["trajs_2d"],
        gt_xyz_cam=gt_cam,
    )


def run_method(
    tracker: PointTracker, seq: SequenceInputs, name: str, streaming: bool = False
) -> dict[str, np.ndarray]:
    """Track the sequence's first-step GT positions through all its steps (learned ones offline).

    The sensor a method needs comes from its name (``+depth``, ``+stereo``), for a learned one from its
    model config. ``streaming``: a learned tracker is scored on what its ``step()`` returns at each step
    (the refined estimate where a window ends, the extrapolation elsewhere), as an agent in the closed
    loop gets it, instead of every step's estimate from the last window that covered it.
    """
    if isinstance(tracker, LearnedTracker):
        stereo, depth = tracker.cfg.stereo, not tracker.cfg.stereo
        run = functools.partial(run_tracker, tracker) if streaming else tracker.track
    else:
        run, stereo, depth = (
            functools.partial(run_tracker, tracker),
            name.endswith("+stereo"),
            name.endswith("+depth"),
        )
    if stereo and seq.events_right is None:
        raise EtsimError(f"method {name} needs stereo, but sequence {seq.id} is mono")
    return run(
        seq.gt_xy[0],
        seq.ref_gray,
        seq.timestamps,
        seq.events,
        seq.sensor,
        depths=seq.depths if depth else None,
        events_right=seq.events_right if stereo else None,
    )


def filled_xyz(pred: dict[str, np.ndarray], K: np.ndarray) -> np.ndarray:
    """``xyz_cam`` with each missing estimate replaced as the module docstring says."""
    xyz = pred["xyz_cam"].copy()
    for k in range(len(xyz)):
        missing = ~np.isfinite(xyz[k]).all(axis=1)
        if not missing.any():
            continue
        if k > 0:
            xyz[k, missing] = xyz[k - 1, missing]
        still = ~np.isfinite(xyz[k]).all(axis=1)
        if still.any():
            measured = xyz[k, ~still, 2]
            z = float(np.median(measured)) if measured.size else 1.0
            xyz[k, still] = backproject(K, pred["xy"][k, still], np.full(int(still.sum()), z))
    return xyz


def image_motion(seq: SequenceInputs) -> float:
    """The median image motion (px per step) of the sequence's points in its GT: slow sequences from fast."""
    return float(np.median(np.linalg.norm(np.diff(seq.gt_xy, axis=0), axis=-1)))


def score(seq: SequenceInputs, pred: dict[str, np.ndarray]) -> dict[str, float]:
    """2D metrics, and 3D metrics (on the steps after the first, as E-3DTrack) when the method gives 3D."""
    out = metrics_2d(seq.timestamps, seq.gt_xy, seq.timestamps, pred["xy"])
    if "xyz_cam" in pred:
        out.update(metrics_3d(seq.gt_xyz_cam[1:], filled_xyz(pred, seq.sensor.K)[1:]))
    return out


def write_predictions(out: Path, name: str, seq: SequenceInputs, pred: dict[str, np.ndarray]) -> None:
    """``id t x y`` text rows and an npz of everything the tracker returned."""
    stem = out / "predictions" / name / seq.id
    stem.parent.mkdir(parents=True, exist_ok=True)
    rows = rows_from_tracks(seq.timestamps, pred["xy"])
    with atomic_path(stem.with_suffix(".txt"), suffix=".txt") as tmp:
        np.savetxt(tmp, rows, fmt=["%d", "%.9f", "%.6f", "%.6f"])
    with atomic_path(stem.with_suffix(".npz"), suffix=".npz") as tmp:
        np.savez_compressed(tmp, timestamps=seq.timestamps, **pred)


#: The folder under the output that keeps each finished sequence's scores: ``<scene>/<key>.json``.
SEQUENCE_DIR = "sequences"


@dataclass(frozen=True)
class SequenceTask:
    """One sequence for every method, in plain values: it pickles for worker processes and Ray."""

    root: str
    entry: dict
    methods: tuple[str, ...]
    checkpoints: tuple[str, ...]
    ablation: bool
    streaming: bool
    out: str
    digest: str
    on_sequence: Callable[[SequenceInputs, dict[str, dict]], None] | None


@functools.lru_cache(maxsize=1)
def _resolved(
    methods: tuple[str, ...], checkpoints: tuple[str, ...], ablation: bool
) -> dict[str, Callable[[], PointTracker]]:
    """:func:`resolve_methods`, once per process for the same arguments: a worker loads each model once."""
    return resolve_methods(list(methods), [Path(p) for p in checkpoints], ablation)


def evaluate_sequence(task: SequenceTask) -> tuple[str, float, dict[str, dict]]:
    """Run every method on one sequence; write its predictions, then its scores file (it is finished).

    Returns ``(sequence id, image motion, {method: metrics})``; ``task.on_sequence(seq, predictions)``
    runs before the scores file is written, in the process that ran the sequence.
    """
    out = Path(task.out)
    seq = load_sequence(Path(task.root), task.entry)
    preds, scores = {}, {}
    for name, factory in _resolved(task.methods, task.checkpoints, task.ablation).items():
        preds[name] = run_method(factory(), seq, name, task.streaming)
        write_predictions(out, name, seq, preds[name])
        scores[name] = score(seq, preds[name])
    if task.on_sequence is not None:
        task.on_sequence(seq, preds)
    motion = image_motion(seq)
    record = {"settings_sha256": task.digest, "motion_px_per_step": motion, "scores": scores}
    write_text_atomic(out / SEQUENCE_DIR / f"{seq.id}.json", json.dumps(record, indent=1))
    return seq.id, motion, scores


def finished_sequence(out: Path, seq_id: str, digest: str) -> tuple[float, dict[str, dict]] | None:
    """A sequence's ``(image motion, scores)`` finished under ``out`` with the settings of ``digest``."""
    try:
        record = json.loads((out / SEQUENCE_DIR / f"{seq_id}.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if not isinstance(record, dict) or record.get("settings_sha256") != digest:
        return None
    return record["motion_px_per_step"], record["scores"]


def evaluate(
    root: Path,
    split: str,
    methods: list[str],
    out: Path,
    on_sequence: Callable[[SequenceInputs, dict[str, dict]], None] | None = None,
    checkpoints: list[Path] = (),
    ablation: bool = False,
    streaming: bool = False,
    compare_to: Sequence[str] = (),
    workers: int = 1,
    ray_address: str | None = None,
    threads: int | None = None,
) -> dict:
    """Run every method on every sequence of ``split``; write predictions and ``results.json``.

    ``checkpoints`` are the trained models the learned methods use (:func:`resolve_methods`);
    ``streaming`` scores them as :func:`run_method` says. Each method named in ``compare_to`` is a
    baseline every other method is paired with, sequence by sequence, its interval resampling scenes
    (``results.json``'s ``comparisons``: :func:`~etsim.eval.comparison.compare_methods`); each sequence's
    :func:`image_motion` is ``motion_px_per_step``.
    ``on_sequence(seq, {method: prediction})`` is called after each sequence (the CLI draws it).

    The sequences run as :func:`etsim.tasks.run_tasks` runs them: in ``workers`` processes or on the Ray
    cluster at ``ray_address``, torch and numba on ``threads`` threads each (``on_sequence`` must then
    pickle). A sequence whose ``sequences/<id>.json`` holds the same settings (its manifest entry, the
    methods, the checkpoints' bytes, the options, the per-sequence thread count) is not run again: a
    killed run resumes at the sequences it had not finished; ``results.json`` is written once, at the end.
    """
    root, out = Path(root), Path(out)
    key = (tuple(methods), tuple(str(p) for p in checkpoints), ablation)
    factories = _resolved(*key)
    unknown = [b for b in compare_to if b not in factories]
    if unknown:
        raise ConfigError(f"compare to {unknown[0]!r}: not among the methods run, {list(factories)}")
    entries = [s for s in load_manifest(root)["sequences"] if s["split"] == split]
    if not entries:
        raise EtsimError(f"{root}: no sequences in split {split!r}")
    settings = {
        "methods": list(factories),
        "checkpoints": [file_checksum(Path(p)) for p in key[1]],
        "streaming": streaming,
        "threads": threads if threads is not None else (1 if workers > 1 or ray_address else None),
    }
    done: dict[str, tuple[float, dict[str, dict]]] = {}
    tasks = []
    for entry in entries:
        text = json.dumps({"entry": entry, **settings}, sort_keys=True)
        digest = hashlib.sha256(text.encode()).hexdigest()
        finished = finished_sequence(out, entry["id"], digest)
        if finished is not None:
            done[entry["id"]] = finished
            continue
        task = SequenceTask(str(root), entry, *key, streaming, str(out), digest, on_sequence)
        tasks.append((task,))
    results_of = run_tasks(
        evaluate_sequence, tasks, workers=workers, ray_address=ray_address, threads=threads
    )
    for seq_id, motion, scores in tqdm(
        results_of, total=len(entries), initial=len(done), desc=f"eval {split}", unit="seq", disable=None
    ):
        done[seq_id] = motion, scores
    ids = [entry["id"] for entry in entries]
    per_method = {name: {i: done[i][1][name] for i in ids} for name in factories}
    results = {
        "dataset": str(root),
        "split": split,
        "streaming": streaming,
        "methods": {
            name: {"mean": mean_over_sequences(list(seqs.values())), "sequences": seqs}
            for name, seqs in per_method.items()
        },
        "comparisons": {b: compare_methods(per_method, b, group_of=scene_of) for b in compare_to},
        "motion_px_per_step": {i: done[i][0] for i in ids},
        "models": {
            name: {**f.args[0].cfg.model_dump(mode="json"), "parameters": count_parameters(f.args[0])}
            for name, f in factories.items()
            if isinstance(f, functools.partial) and f.func is LearnedTracker
        },
    }
    write_text_atomic(out / "results.json", json.dumps(results, indent=1))
    return results
