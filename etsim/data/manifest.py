"""``manifest.json``: the index of a generated dataset (scenes, sequences, config, code version)."""

from __future__ import annotations

import json
from pathlib import Path

from etsim.errors import EtsimError

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "etsim-evd/1"


def load_manifest(root: Path) -> dict:
    """The manifest of the dataset at ``root``, its format and sequence entries checked."""
    path = Path(root) / MANIFEST
    if not path.is_file():
        raise EtsimError(f"{path}: no dataset manifest (is {root} a dataset directory?)")
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise EtsimError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(manifest, dict):
        raise EtsimError(f"{path}: must hold a JSON object, got {type(manifest).__name__}")
    if manifest.get("format") != MANIFEST_FORMAT:
        raise EtsimError(f"{path}: unknown format {manifest.get('format')!r}, expected {MANIFEST_FORMAT!r}")
    scenes, sequences = manifest.get("scenes", {}), manifest.get("sequences")
    if not isinstance(scenes, dict) or not all(isinstance(s, dict) for s in scenes.values()):
        raise EtsimError(f"{path}: 'scenes' must map scene names to objects")
    if not isinstance(sequences, list):
        raise EtsimError(f"{path}: 'sequences' must be a list")
    for i, seq in enumerate(sequences):
        if not isinstance(seq, dict):
            raise EtsimError(f"{path}: sequences[{i}] must be an object")
        for name in ("id", "split", "file"):
            if not isinstance(seq.get(name), str) or not seq[name]:
                raise EtsimError(f"{path}: sequences[{i}] has no string {name!r}")
        if "/" not in seq["id"]:
            raise EtsimError(f"{path}: sequences[{i}] id {seq['id']!r} is not '<scene>/<sequence key>'")
    return manifest
