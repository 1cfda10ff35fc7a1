"""Reading a generated dataset as a whole: its manifest, the paper's statistics, integrity checks."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from etsim.data.manifest import MANIFEST, load_manifest
from etsim.data.scene_file import SceneFile, file_checksum
from etsim.errors import EtsimError

#: EvD-PointOdyssey's figures (the paper's supplementary, "Dataset Statistics").
PAPER = {
    "train": {"scenes": 100, "sequences": 2847},
    "test": {"scenes": 11, "sequences": 312},
    "lengths_pct": {30: 42, 24: 28, 16: 18, 12: 12},
    "points_per_sequence": 18.3,
    "displacement_px_per_frame": 4.2,
    "depth_range_m": (1.2, 28.5),
}


@dataclass
class SplitStats:
    """What the paper reports for one split."""

    scenes: int
    sequences: int
    lengths: Counter
    points_mean: float
    displacement_px: float
    depth_range_m: tuple[float, float]


def dataset_stats(root: Path) -> dict[str, SplitStats]:
    """Per split: scenes, sequences, lengths, points per sequence, displacement, depth range.

    Displacement is the mean step of every point between consecutive steps (all are visible inside a
    sequence); the depth range is the mean over sequences of their point depths' min and max.
    """
    root = Path(root)
    manifest = load_manifest(root)
    out = {}
    for split in ("train", "test"):
        seqs = [s for s in manifest["sequences"] if s["split"] == split]
        scenes = sorted({s["scene"] for s in seqs})
        steps, lo, hi = [], [], []
        for scene in scenes:
            with SceneFile(root / manifest["scenes"][scene]["file"]) as f:
                for s in (s for s in seqs if s["scene"] == scene):
                    a = f.sequence(s["id"].split("/", 1)[1])
                    steps.append(np.linalg.norm(np.diff(a["trajs_2d"], axis=0), axis=-1).ravel())
                    lo.append(float(a["point_depth"].min()))
                    hi.append(float(a["point_depth"].max()))
        out[split] = SplitStats(
            scenes=len(scenes),
            sequences=len(seqs),
            lengths=Counter(s["length"] for s in seqs),
            points_mean=float(np.mean([s["n_points"] for s in seqs])) if seqs else float("nan"),
            displacement_px=float(np.concatenate(steps).mean()) if steps else float("nan"),
            depth_range_m=(float(np.mean(lo)), float(np.mean(hi))) if lo else (float("nan"), float("nan")),
        )
    return out


def format_stats(stats: dict[str, SplitStats]) -> str:
    """A table of our figures beside the paper's; a split without sequences shows ``-`` for its figures."""
    rows = ["| | train | test | paper (train / test) |", "|---|---|---|---|"]
    tr, te = stats["train"], stats["test"]

    def cells(figure: Callable[[SplitStats], str]) -> str:
        return " | ".join(figure(s) if s.sequences else "-" for s in (tr, te))

    rows.append(
        f"| scenes | {tr.scenes} | {te.scenes} | {PAPER['train']['scenes']} / {PAPER['test']['scenes']} |"
    )
    rows.append(
        f"| sequences | {tr.sequences} | {te.sequences} | "
        f"{PAPER['train']['sequences']} / {PAPER['test']['sequences']} |"
    )
    for length, pct in PAPER["lengths_pct"].items():
        share = cells(lambda s, n=length: f"{100 * s.lengths[n] / s.sequences:.0f} %")
        rows.append(f"| {length}-step sequences | {share} | {pct} % |")
    points = cells(lambda s: f"{s.points_mean:.1f}")
    rows.append(f"| points per sequence | {points} | {PAPER['points_per_sequence']} |")
    rows.append(
        f"| displacement (px/step) | {cells(lambda s: f'{s.displacement_px:.2f}')} | "
        f"{PAPER['displacement_px_per_frame']} |"
    )
    depth = cells(lambda s: f"{s.depth_range_m[0]:.2f}-{s.depth_range_m[1]:.2f}")
    paper = PAPER["depth_range_m"]
    rows.append(f"| depth range (m) | {depth} | {paper[0]}-{paper[1]} |")
    return "\n".join(rows)


def check_dataset(root: Path) -> list[str]:
    """Every problem found: an unfinished run, missing or changed scene files, unreadable or bad sequences."""
    root = Path(root)
    manifest = load_manifest(root)
    problems = []
    if not manifest.get("complete", False):
        config = manifest.get("config", {})
        n = config.get("train_scenes", 0) + config.get("test_scenes", 0)
        problems.append(
            f"{root / MANIFEST}: incomplete: {len(manifest['scenes'])} of {n} scenes; "
            f"rerun `etsim dataset generate` with the same --config and --out to finish it"
        )
    for scene, entry in manifest["scenes"].items():
        keys = [s["id"].split("/", 1)[1] for s in manifest["sequences"] if s["scene"] == scene]
        problems += scene_problems(root / entry["file"], entry["checksum"], keys, scene)
    return problems


def scene_problems(path: Path, checksum: str, keys: list[str], scene: str) -> list[str]:
    """One scene file's problems, as ``dataset check`` and ``generate`` (before it keeps a scene) test it."""
    if not path.is_file():
        return [f"{path}: missing (scene {scene})"]
    if file_checksum(path) != checksum:
        return [f"{path}: checksum mismatch: truncated, corrupted or changed (scene {scene})"]
    sidecar_problem = _sidecar_problem(path.with_suffix(".json"), checksum, scene)
    if sidecar_problem:
        return [sidecar_problem]
    try:
        with SceneFile(path) as f:
            if f.sequence_keys != sorted(keys):
                return [f"{path}: holds sequences {f.sequence_keys}, but its entries list {sorted(keys)}"]
            for key in keys:
                f.sequence(key)
            f.check_events("left")
            if f.stereo:
                f.check_events("right")
    except EtsimError as err:
        return [str(err)]
    return []


def _sidecar_problem(sidecar: Path, checksum: str, scene: str) -> str | None:
    """What is wrong with a scene's sidecar JSON (``generate`` counts a scene done by it), or None."""
    rerun = "rerun `etsim dataset generate` with the same --config and --out to make the scene again"
    if not sidecar.is_file():
        return f"{sidecar}: missing (the sidecar of scene {scene}); {rerun}"
    try:
        entry = json.loads(sidecar.read_text())
    except (OSError, ValueError) as err:
        return f"{sidecar}: not readable JSON ({err}); {rerun}"
    if not isinstance(entry, dict) or entry.get("checksum") != checksum:
        return f"{sidecar}: its checksum does not match the scene file's; {rerun}"
    return None
