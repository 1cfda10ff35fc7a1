"""The EvD dataset as a torch ``Dataset``: one item per sequence of a split, event tensors built on the fly.

A dataset directory holds ``manifest.json`` (format :data:`MANIFEST_FORMAT`: the scenes, and per sequence
its ``id`` ``"<scene>/<key>"``, ``split``, ``file`` and the file's ``checksum``) and the scene files
(:mod:`etsim.data.scene_file`). Scene files open lazily, once per process, and no HDF5 handle survives a
fork or a pickle, so ``DataLoader(num_workers > 0)`` works; :func:`collate` pads batches of unequal size.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from etsim.data.manifest import MANIFEST, load_manifest
from etsim.data.scene_file import SceneFile, file_checksum
from etsim.errors import ConfigError, EtsimError
from etsim.events.events_file import EventFile
from etsim.events.representations import DEFAULT_REPRESENTATION, REPRESENTATIONS, represent
from etsim.events.types import to_us

CAMERAS = ("auto", "left", "stereo")
#: Depth range of the mono+depth input (DESIGN §4), metres.
DEPTH_RANGE_M = (0.9, 50.0)
#: Item keys with a leading step axis T, and those whose second axis is the point axis N.
STEP_KEYS = (
    "events",
    "events_right",
    "depth",
    "trajs_2d",
    "trajs_3d",
    "trajs_3d_cam",
    "visibs",
    "intrinsics",
    "extrinsics",
    "timestamps",
    "disparity",
)
POINT_KEYS = ("trajs_2d", "trajs_3d", "trajs_3d_cam", "visibs", "disparity")


def normalize_depth(depth: np.ndarray) -> np.ndarray:
    """Depth in metres mapped to [0, 1] as the mono+depth input: ``(clip(D, 0.9, 50) - 0.9) / (50 - 0.9)``."""
    lo, hi = DEPTH_RANGE_M
    return ((np.clip(depth, lo, hi) - lo) / (hi - lo)).astype(np.float32)


@dataclass(frozen=True)
class _Entry:
    """One sequence of the split: its id, its scene file (relative to the root) and that file's checksum."""

    id: str
    file: str
    key: str
    checksum: str | None


@dataclass
class _OpenScene:
    """A scene file opened in this process, with the event files of its cameras."""

    scene: SceneFile
    left: EventFile
    right: EventFile | None

    def close(self) -> None:
        """Close every handle."""
        for f in (self.scene, self.left, self.right):
            if f is not None:
                f.close()


class EvdDataset(torch.utils.data.Dataset):
    """The sequences of one split of an EvD dataset, each item a dict of tensors (see ``__getitem__``).

    ``cameras``: ``"left"`` reads the left camera only, ``"stereo"`` requires stereo scenes and adds the
    right camera's events, disparity and baseline, ``"auto"`` adds them wherever the scene is stereo.
    ``verify`` checks each scene file's SHA-256 against the manifest before a process first reads it.
    """

    def __init__(
        self,
        root: str | os.PathLike,
        split: str,
        *,
        representation: str = DEFAULT_REPRESENTATION,
        bins: int = 5,
        cameras: str = "auto",
        verify: bool = True,
    ) -> None:
        self.root = Path(root)
        if representation not in REPRESENTATIONS:
            raise ConfigError(
                f"unknown event representation {representation!r}; valid: {', '.join(REPRESENTATIONS)}"
            )
        if isinstance(bins, bool) or not isinstance(bins, int) or bins < 1:
            raise ConfigError(f"bins must be a positive integer, got {bins!r}")
        if cameras not in CAMERAS:
            raise ConfigError(f"cameras must be one of {', '.join(CAMERAS)}, got {cameras!r}")
        self.split, self.representation, self.bins = split, representation, bins
        self.cameras, self.verify = cameras, verify
        manifest = load_manifest(self.root)
        self.manifest_path = self.root / MANIFEST
        self._entries = self._select(manifest, split)
        self._open: dict[str, _OpenScene] = {}
        self._pid = os.getpid()
        #: Verified scene files with the (size, mtime) they had then: unchanged ones are not hashed again.
        self._verified: dict[str, tuple[int, int]] = {}

    def _select(self, manifest: dict, split: str) -> list[_Entry]:
        """The split's entries, with their files present and, for ``verify``, a checksum each."""
        path, scenes = self.manifest_path, manifest.get("scenes", {})
        splits = {s["split"] for s in manifest["sequences"]} | {
            s["split"] for s in scenes.values() if isinstance(s.get("split"), str)
        }
        if split not in splits:
            raise EtsimError(f"{path}: unknown split {split!r}; the manifest has {', '.join(sorted(splits))}")
        entries = []
        for seq in manifest["sequences"]:
            if seq["split"] != split:
                continue
            checksum = seq.get("checksum", scenes.get(seq.get("scene"), {}).get("checksum"))
            if self.verify and not isinstance(checksum, str):
                raise EtsimError(f"{path}: sequence {seq['id']} has no checksum (pass verify=False to skip)")
            if not (self.root / seq["file"]).is_file():
                raise EtsimError(f"{self.root / seq['file']}: scene file of sequence {seq['id']} is missing")
            scene = scenes.get(seq.get("scene"), {})
            if self.cameras == "stereo" and scene.get("stereo") is False:
                raise EtsimError(f"{path}: sequence {seq['id']} is from a mono scene, but cameras='stereo'")
            entries.append(_Entry(seq["id"], seq["file"], seq["id"].rsplit("/", 1)[1], checksum))
        if not entries:
            raise EtsimError(f"{path}: split {split!r} has no sequences")
        return entries

    def __len__(self) -> int:
        return len(self._entries)

    @property
    def ids(self) -> list[str]:
        """The sequence ids of the split, in item order."""
        return [e.id for e in self._entries]

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_open"] = {}  # HDF5 handles do not pickle; the receiving process opens its own
        return state

    def _scene(self, entry: _Entry) -> _OpenScene:
        """The scene file of ``entry``, opened (and verified) on this process's first use."""
        if self._pid != os.getpid():  # a forked worker: the parent's handles are not safe to use here
            self._open, self._pid = {}, os.getpid()
        if entry.file in self._open:
            return self._open[entry.file]
        path = self.root / entry.file
        if self.verify:
            self._check(path, entry)
        scene = SceneFile(path)
        try:
            left = scene.events("left")
            right = scene.events("right") if scene.stereo and self.cameras != "left" else None
        except EtsimError:
            scene.close()
            raise
        if self.cameras == "stereo" and right is None:
            scene.close()
            left.close()
            raise EtsimError(f"{path}: a mono scene, but the dataset was opened with cameras='stereo'")
        self._open[entry.file] = _OpenScene(scene, left, right)
        return self._open[entry.file]

    def _check(self, path: Path, entry: _Entry) -> None:
        """Raise unless ``path`` hashes to the manifest's checksum (skipped while it is unchanged since)."""
        try:
            st = path.stat()
            stamp = (st.st_size, st.st_mtime_ns)
            if self._verified.get(entry.file) == stamp:
                return
            actual = file_checksum(path)
        except OSError as err:
            raise EtsimError(f"{path}: cannot read the scene file ({err})") from None
        if actual != entry.checksum:
            raise EtsimError(
                f"{path}: checksum mismatch: the file is corrupted or was changed; "
                f"run `etsim dataset check {self.root}`"
            )
        self._verified[entry.file] = stamp

    def close(self) -> None:
        """Close the scene files this process opened (they reopen on the next item)."""
        for scene in self._open.values():
            scene.close()
        self._open = {}

    def __getitem__(self, i: int) -> dict[str, torch.Tensor | str]:
        """Sequence ``i`` as tensors (T steps, N points, H x W pixels).

        ``events`` (T, 2*bins, H, W) float32: at step k the representation of the events in
        ``[t_{k-1}, t_k)``, ``t_k = to_us(timestamps[k])`` and ``t_{-1} = t_0 - (t_1 - t_0)``;
        ``depth`` (T, 1, H, W) normalised by :func:`normalize_depth`; ``ref_gray`` (1, H, W); ``trajs_2d``
        (T, N, 2) px; ``trajs_3d`` (T, N, 3) world and ``trajs_3d_cam`` (T, N, 3) camera frame, metres;
        ``visibs`` (T, N) bool; ``intrinsics`` (T, 3, 3); ``extrinsics`` (T, 4, 4) world-to-camera;
        ``timestamps`` (T,) float64 s; ``id`` str; with the right camera also ``events_right``,
        ``disparity`` (T, N) px and ``baseline`` () m. Float tensors are float32 except ``timestamps``.
        """
        entry = self._entries[i]
        opened = self._scene(entry)
        path = opened.scene.path
        a = opened.scene.sequence(entry.key)
        T = len(a["timestamps"])
        t_us = to_us(a["timestamps"])
        if T < 2 or np.any(np.diff(t_us) <= 0):
            raise EtsimError(
                f"{path}: sequence {entry.key}: timestamps must be at least 2 and increase by >= 1 µs"
            )
        edges = np.concatenate([[2 * t_us[0] - t_us[1]], t_us])
        H, W = opened.scene.height, opened.scene.width
        E = a["extrinsics"]
        cam = np.einsum("tij,tnj->tni", E[:, :3, :3], a["trajs_3d"]) + E[:, None, :3, 3]
        item: dict[str, torch.Tensor | str] = {
            "id": entry.id,
            "events": self._events(opened.left, edges, H, W, entry),
            "depth": torch.from_numpy(normalize_depth(a["depths"])[:, None]),
            "ref_gray": _f32(a["ref_gray"][None]),
            "trajs_2d": _f32(a["trajs_2d"]),
            "trajs_3d": _f32(a["trajs_3d"]),
            "trajs_3d_cam": _f32(cam),
            "visibs": torch.from_numpy(a["visibs"].astype(bool)),
            "intrinsics": _f32(a["intrinsics"]),
            "extrinsics": _f32(E),
            "timestamps": torch.from_numpy(a["timestamps"].astype(np.float64)),
        }
        if opened.right is not None:
            item["events_right"] = self._events(opened.right, edges, H, W, entry)
            item["disparity"] = _f32(a["disparity"])
            item["baseline"] = _f32(a["baseline"])
        return item

    def _events(self, events: EventFile, edges: np.ndarray, H: int, W: int, entry: _Entry) -> torch.Tensor:
        """The representation of each window ``[edges[k], edges[k+1])``, stacked to (T, 2*bins, H, W)."""
        try:
            frames = [
                represent(self.representation, events.window(t0, t1), int(t0), int(t1), H, W, self.bins)
                for t0, t1 in itertools.pairwise(edges)
            ]
        except (OSError, EtsimError) as err:  # a corrupted chunk, or events off the image or unsorted
            raise EtsimError(f"{events.path}: sequence {entry.key}: bad events ({err})") from None
        return torch.from_numpy(np.stack(frames))


def _f32(a: np.ndarray) -> torch.Tensor:
    """A float32 tensor of ``a``."""
    return torch.as_tensor(a, dtype=torch.float32)


def collate(items: list[dict]) -> dict:
    """Batch items of unequal T and N: pad to the largest, with masks ``step_valid`` (B, T), ``valid`` (B, N).

    Padding repeats the last step along T and the last point along N, so padded geometry stays finite and
    consistent (invertible poses, positive depths, no NaN before masking); ``visibs`` is False wherever
    ``step_valid`` or ``valid`` is. ``id`` becomes a list. Items must share their keys and image size.
    """
    if not items:
        raise EtsimError("collate needs at least one item")
    keys = set(items[0])
    for item in items[1:]:
        if set(item) != keys:
            raise EtsimError(
                f"batch mixes items with keys {sorted(keys ^ set(item))} and without (stereo and mono "
                f"scenes?): {items[0]['id']}, {item['id']}; use cameras='left' or 'stereo'"
            )
    T = max(item["timestamps"].shape[0] for item in items)
    N = max(item["trajs_2d"].shape[1] for item in items)
    out: dict = {"id": [item["id"] for item in items]}
    for key in sorted(keys - {"id"}):
        padded = []
        for item in items:
            x = item[key]
            if key in STEP_KEYS:
                x = _pad_edge(x, 0, T)
            if key in POINT_KEYS:
                x = _pad_edge(x, 1, N)
            padded.append(x)
        shapes = {tuple(x.shape) for x in padded}
        if len(shapes) > 1:
            raise EtsimError(f"batch items differ in {key} shape {sorted(shapes)}: {out['id']}")
        out[key] = torch.stack(padded)
    out["step_valid"] = torch.stack([torch.arange(T) < item["timestamps"].shape[0] for item in items])
    out["valid"] = torch.stack([torch.arange(N) < item["trajs_2d"].shape[1] for item in items])
    out["visibs"] = out["visibs"] & out["step_valid"][:, :, None] & out["valid"][:, None, :]
    return out


def _pad_edge(x: torch.Tensor, dim: int, size: int) -> torch.Tensor:
    """``x`` extended along ``dim`` to ``size`` by repeating its last slice (zeros if it has none)."""
    n = x.shape[dim]
    if n == size:
        return x
    shape = list(x.shape)
    shape[dim] = size - n
    fill = x.narrow(dim, n - 1, 1).expand(shape) if n else x.new_zeros(shape)
    return torch.cat([x, fill], dim=dim)
