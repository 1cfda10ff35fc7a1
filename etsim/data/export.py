"""One sequence as PointOdyssey's ``anno.npz``, for loaders written for PointOdyssey.

Keys ``trajs_2d``, ``trajs_3d``, ``valids``, ``visibs``, ``intrinsics``, ``extrinsics``, in this
project's conventions (OpenCV camera, ``extrinsics`` = world-to-camera). PointOdyssey's own files use
a flipped camera (docs/design.md §3): a loader that undoes it must not here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from etsim.data.manifest import MANIFEST, load_manifest
from etsim.data.scene_file import SceneFile
from etsim.errors import EtsimError
from etsim.files import atomic_path


def export_anno(root: Path, sequence_id: str, out: Path) -> Path:
    """Write sequence ``sequence_id`` (``<scene>/<key>``) of the dataset at ``root`` to ``out`` (.npz)."""
    manifest = load_manifest(root)
    entry = next((s for s in manifest["sequences"] if s["id"] == sequence_id), None)
    if entry is None:
        raise EtsimError(f"{Path(root) / MANIFEST}: no sequence {sequence_id!r}")
    with SceneFile(Path(root) / entry["file"]) as f:
        a = f.sequence(sequence_id.split("/", 1)[1])
    with atomic_path(out, suffix=".npz") as tmp:
        np.savez_compressed(
            tmp,
            trajs_2d=a["trajs_2d"].astype(np.float32),
            trajs_3d=a["trajs_3d"].astype(np.float32),
            valids=np.ones_like(a["visibs"], dtype=bool),
            visibs=a["visibs"],
            intrinsics=a["intrinsics"].astype(np.float32),
            extrinsics=a["extrinsics"].astype(np.float32),
        )
    return Path(out)
