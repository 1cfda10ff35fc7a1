"""Dataset generation: one task per scene, in parallel processes or on Ray; resumable, deterministic.

Each task simulates a scene, tracks ground-truth points, selects windows by Algorithm 1 and writes
the scene file; it depends on the config and the scene index alone. A scene is done when its
``scenes/<id>.h5`` and the sidecar ``scenes/<id>.json`` (its manifest entries, written last) both
exist and agree on the checksum, and the file passes ``dataset check``'s tests (else it is made again);
``manifest.json`` is rebuilt from the sidecars of the finished scenes after every run, so it never lists a
half-written file. A run holds the folder's lock file (:data:`LOCK`) with its pool workers, which die with
it: a rerun never races a killed run's workers.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
from tqdm import tqdm

import etsim
from etsim.config import dump_yaml
from etsim.data.config import DatasetConfig
from etsim.data.inspect import scene_problems
from etsim.data.manifest import MANIFEST, MANIFEST_FORMAT
from etsim.data.scene_file import SequenceData, file_checksum, sequence_key, write_scene_file
from etsim.data.selection import select_sequences
from etsim.errors import EtsimError
from etsim.events.config import load_event_config
from etsim.events.simulate import EVENT_FILES, TRACKING_FILE, SimulateJob, simulate
from etsim.files import remove_temp_files, run_lock, write_text_atomic
from etsim.geometry import invert_pose
from etsim.render.frame import CameraView
from etsim.scene import build_scene
from etsim.scene.build import BuiltScene
from etsim.scene.generate import generate_scene
from etsim.scene.spec import SceneSpec
from etsim.sim import SceneSim
from etsim.tasks import run_tasks
from etsim.tracks.ground_truth import BodyPoints, BodyPoses, body_poses, detect_candidates, observe

#: The lock file in the output folder, naming the PID of the run that writes there.
LOCK = ".generate.lock"


def code_version() -> str:
    """The package version, with the git commit when run from a checkout."""
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=Path(etsim.__file__).parent,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        sha = ""
    return f"{etsim.__version__}+{sha}" if sha else etsim.__version__


def scene_spec(cfg: DatasetConfig, index: int) -> SceneSpec:
    """Scene ``index`` of the dataset: a generated spec with the dataset's camera and motion scale."""
    kind = cfg.kinds[index % len(cfg.kinds)]
    spec = generate_scene(_scene_seed(cfg, index), kind, name=cfg.scene_id(index))
    camera = spec.camera.model_copy(update={"mode": cfg.camera, "width": cfg.width, "height": cfg.height})
    traj = spec.trajectory
    if traj.kind == "lookat":
        s = cfg.motion_scale
        traj = traj.model_copy(
            update={
                "max_speed": traj.max_speed * s,
                "max_accel": traj.max_accel * s * s,
                "max_angular_speed_deg": traj.max_angular_speed_deg * s,
                "max_angular_accel_deg": traj.max_angular_accel_deg * s * s,
            }
        )
    return spec.model_copy(update={"camera": camera, "trajectory": traj})


def _scene_seed(cfg: DatasetConfig, index: int) -> int:
    return int(np.random.SeedSequence([cfg.seed, index]).generate_state(1)[0])


# --------------------------------------------------------------------------------------------- one scene


def generate_one(cfg_json: str, index: int, out_dir: str) -> dict:
    """The per-scene task (plain arguments, so it pickles for processes and Ray); returns the sidecar."""
    cfg = DatasetConfig.model_validate_json(cfg_json)
    out = Path(out_dir)
    scene_id = cfg.scene_id(index)
    spec = scene_spec(cfg, index)
    scene = build_scene(spec)
    work = out / "work" / scene_id
    job = SimulateJob(
        scene_yaml=dump_yaml(spec),
        scene_name=scene_id,
        seconds=cfg.seconds,
        config=load_event_config(cfg.events),
        seed=_scene_seed(cfg, index),
        tracking_rate=cfg.tracking_rate,
        bound_px=cfg.bound_px,
        min_rate_hz=min(cfg.tracking_rate, cfg.max_render_rate_hz),
        max_rate_hz=cfg.max_render_rate_hz,
        gray=True,
        segmentation=True,
    )
    report = simulate(scene, job, work)
    sequences = scene_sequences(cfg, scene, work / TRACKING_FILE, _scene_seed(cfg, index))
    path = out / "scenes" / f"{scene_id}.h5"
    attrs = {
        "scene": scene_id,
        "split": cfg.split_of(index),
        "kind": spec.kind,
        "scene_seed": spec.seed,
        "stereo": scene.stereo,
        "tracking_rate": cfg.tracking_rate,
        "scene_yaml": dump_yaml(spec),
    }
    events = [work / name for name in EVENT_FILES[: len(scene.camera_ids)]]
    write_scene_file(path, events, sequences, attrs, scene.baseline if scene.stereo else None)
    checksum = file_checksum(path)
    sidecar = {
        "scene": scene_id,
        "config_sha256": config_digest(cfg),
        "file": f"scenes/{scene_id}.h5",
        "split": cfg.split_of(index),
        "kind": spec.kind,
        "stereo": scene.stereo,
        "checksum": checksum,
        "n_sequences": len(sequences),
        "renders": report.total_renders,
        "events": report.total_events,
        "sequences": [
            {"key": sequence_key(k), "start": s.start, "length": s.length, "n_points": s.n_points}
            for k, s in enumerate(sequences)
        ],
    }
    write_text_atomic(out / "scenes" / f"{scene_id}.json", json.dumps(sidecar, indent=1))
    shutil.rmtree(work, ignore_errors=True)
    return sidecar


def scene_sequences(
    cfg: DatasetConfig, scene: BuiltScene, tracking_path: Path, seed: int
) -> list[SequenceData]:
    """Algorithm 1 over the simulated scene: candidates detected at each start step, tracked over windows.

    Candidates at step ``s`` come from a generator seeded by ``(seed, s)``: the same points every time
    a start step is looked at again.
    """
    with h5py.File(tracking_path, "r") as f:
        return _select_and_gather(cfg, scene, f, seed)


def _select_and_gather(cfg: DatasetConfig, scene: BuiltScene, f: h5py.File, seed: int) -> list[SequenceData]:
    """:func:`scene_sequences` on an open tracking file (images are read step by step, not all at once)."""
    t, K, T_wc = f["t"][:], f["K"][:], f["T_wc"][:]
    T_wc_right = f["right"]["T_wc"][:] if scene.stereo else None
    poses = _body_poses(scene, t)
    n_max = max(cfg.selection.lengths)
    cache: dict[int, tuple] = {}

    def views(k: int) -> list[CameraView]:
        left = CameraView(
            gray=f["gray"][k],
            rgb=np.zeros((*f["gray"].shape[1:], 3), np.uint8),
            depth=f["depth"][k],
            K=K,
            T_wc=T_wc[k],
            body_id=f["body_id"][k],
        )
        if not scene.stereo:
            return [left]
        depth = f["right"]["depth"][k]  # the right view serves the visibility test only
        return [left, CameraView(gray=depth * 0, rgb=left.rgb, depth=depth, K=K, T_wc=T_wc_right[k])]

    def tracks(s: int) -> tuple:
        if s not in cache:
            cache.clear()  # start steps only grow: keep one
            v0 = views(s)[0]
            rng = np.random.default_rng([seed, s])
            xy = detect_candidates(v0, cfg.candidates, rng, uniform_share=cfg.uniform_share)
            points = BodyPoints.anchor(v0, xy, poses[s])
            obs = [
                observe(
                    points, poses[k], views(k), depth_tol_m=cfg.depth_tol_m, depth_tol_rel=cfg.depth_tol_rel
                )
                for k in range(s, min(s + n_max, len(t)))
            ]
            cache[s] = (points, obs)
        return cache[s]

    def window(s: int, length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        _, obs = tracks(s)
        obs = obs[:length]
        vis = np.stack([o.visible & (o.visible_right if o.visible_right is not None else True) for o in obs])
        return np.stack([o.xy for o in obs]), vis, np.stack([o.depth for o in obs])

    out = []
    for seq in select_sequences(len(t), window, cfg.selection):
        points, obs = tracks(seq.start)
        obs, idx = obs[: seq.length], seq.points
        steps = slice(seq.start, seq.start + seq.length)
        arrays = {
            "trajs_2d": np.stack([o.xy[idx] for o in obs]),
            "trajs_3d": np.stack([o.world[idx] for o in obs]),
            "visibs": np.stack([o.visible[idx] for o in obs]),
            "intrinsics": np.repeat(K[None], seq.length, axis=0),
            "extrinsics": np.stack([invert_pose(T) for T in T_wc[steps]]),
            "timestamps": t[steps].copy(),
            "depths": f["depth"][steps].astype(np.float32),
            "ref_gray": f["gray"][seq.start].astype(np.float32),
            "point_depth": np.stack([o.depth[idx] for o in obs]).astype(np.float32),
            "body_ids": points.body_id[idx].astype(np.int32),
        }
        if scene.stereo:
            arrays["disparity"] = np.stack([o.disparity[idx] for o in obs]).astype(np.float32)
        out.append(SequenceData(start=seq.start, arrays=arrays))
    return out


def _body_poses(scene: BuiltScene, times: np.ndarray) -> list[BodyPoses]:
    """Every body's world pose at each tracking step, from the same deterministic sim as the render."""
    sim = SceneSim(scene)
    poses = []
    for t in times:
        sim.advance_to(float(t))
        poses.append(body_poses(sim))
    return poses


# --------------------------------------------------------------------------------------------- a dataset


def config_digest(cfg: DatasetConfig) -> str:
    """SHA-256 of the config's JSON: each sidecar names the config that made its scene."""
    return hashlib.sha256(cfg.model_dump_json().encode()).hexdigest()


def finished_scenes(cfg: DatasetConfig, out: Path) -> dict[int, dict]:
    """Scenes whose file and sidecar both exist and agree, and whose file passes ``dataset check``.

    A sidecar that is not JSON is debris of an interrupted write elsewhere: its scene is made again. One
    of another config (a run killed before its manifest, then started with another ``--config`` on the
    same ``--out``) is an error, as a manifest of another config is; sidecars written before etsim
    recorded the config are taken on the manifest's word (:func:`_check_same_config`). A scene file that
    ``dataset check`` would reject is made again, its sidecar and work folder removed first; each such
    scene and its problem are printed to stderr.
    """
    done, digest = {}, config_digest(cfg)
    for index in range(cfg.n_scenes):
        scene = cfg.scene_id(index)
        sidecar, h5 = out / "scenes" / f"{scene}.json", out / "scenes" / f"{scene}.h5"
        if sidecar.is_file() and h5.is_file():
            try:
                entry = json.loads(sidecar.read_text())
            except json.JSONDecodeError:
                continue
            if not isinstance(entry, dict):
                continue
            if entry.get("config_sha256", digest) != digest:
                raise EtsimError(f"{sidecar}: written by another dataset config; use a new --out folder")
            keys = [s["key"] for s in entry.get("sequences", []) if isinstance(s, dict) and "key" in s]
            problems = scene_problems(h5, entry.get("checksum", ""), keys, scene)
            if not problems:
                done[index] = entry
            else:
                tqdm.write(f"etsim: {scene}: generating it again: {problems[0]}", file=sys.stderr)
                sidecar.unlink()
                shutil.rmtree(out / "work" / scene, ignore_errors=True)
    return done


def write_manifest(cfg: DatasetConfig, out: Path, done: dict[int, dict]) -> Path:
    """``manifest.json`` from the finished scenes' sidecars, in scene order."""
    scenes, sequences = {}, []
    for index in sorted(done):
        entry = done[index]
        scenes[entry["scene"]] = {
            k: entry[k] for k in ("file", "split", "kind", "stereo", "checksum", "n_sequences")
        }
        for s in entry["sequences"]:
            sequences.append(
                {
                    "id": f"{entry['scene']}/{s['key']}",
                    "scene": entry["scene"],
                    "split": entry["split"],
                    "start": s["start"],
                    "length": s["length"],
                    "n_points": s["n_points"],
                    "file": entry["file"],
                    "checksum": entry["checksum"],
                }
            )
    manifest = {
        "format": MANIFEST_FORMAT,
        "name": cfg.name,
        "config": cfg.model_dump(mode="json"),
        "code_version": code_version(),
        "complete": len(done) == cfg.n_scenes,
        "scenes": scenes,
        "sequences": sequences,
    }
    return write_text_atomic(out / MANIFEST, json.dumps(manifest, indent=1))


def generate_dataset(
    cfg: DatasetConfig,
    out: Path,
    *,
    workers: int = 1,
    ray_address: str | None = None,
    progress: bool | None = None,
) -> Path:
    """Generate every unfinished scene of ``cfg`` into ``out``; write the manifest; return its path."""
    out = Path(out)
    (out / "scenes").mkdir(parents=True, exist_ok=True)
    with run_lock(out / LOCK):
        for folder in (out, out / "scenes"):  # what a killed run's atomic writes left
            remove_temp_files(folder)
        _check_same_config(cfg, out)
        done = finished_scenes(cfg, out)
        todo = [i for i in range(cfg.n_scenes) if i not in done]
        args = [(cfg.model_dump_json(), i, str(out)) for i in todo]
        bar = tqdm(
            total=cfg.n_scenes,
            initial=len(done),
            desc=f"dataset {cfg.name}",
            unit="scene",
            disable=progress is False,
        )
        try:
            tasks = run_tasks(generate_one, args, workers=workers, ray_address=ray_address, lock=out / LOCK)
            for sidecar in tasks:
                done[int(sidecar["scene"].rsplit("_", 1)[1])] = sidecar
                bar.update()
                bar.set_postfix(sequences=sum(d["n_sequences"] for d in done.values()))
        finally:
            bar.close()
            write_manifest(cfg, out, done)
        shutil.rmtree(out / "work", ignore_errors=True)
        return out / MANIFEST


def _check_same_config(cfg: DatasetConfig, out: Path) -> None:
    """Refuse to mix two datasets in one folder: a manifest there must come from the same config."""
    path = out / MANIFEST
    if path.is_file():
        try:
            old = json.loads(path.read_text()).get("config")
        except json.JSONDecodeError as err:
            raise EtsimError(
                f"{path}: not valid JSON ({err}); delete it and rerun: the scenes' own sidecars rebuild it"
            ) from None
        if old != cfg.model_dump(mode="json"):
            raise EtsimError(f"{path}: written by another dataset config; use a new --out folder")
