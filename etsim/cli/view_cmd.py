"""``etsim view DATASET_OR_EPISODE [--sequence ID] [--spawn] [--out FILE.rrd]``: a rerun recording.

``DATASET_OR_EPISODE`` is a folder of ``etsim dataset generate`` (one sequence: ``--sequence``, default
the first) or an episode folder of ``etsim eval vo`` (``OUT/<agent>/<episode>``, holding
``episode.npz``). The recording goes to ``--out`` (default: ``recording.rrd`` in the episode folder, or
``out/view/<scene>_<key>.rrd`` for a dataset sequence) and/or a live viewer (``--spawn``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from etsim.data.manifest import MANIFEST, load_manifest
from etsim.errors import EtsimError

EPISODE_FILE = "episode.npz"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``view``."""
    p = sub.add_parser("view", help="a rerun recording of a dataset sequence or an eval vo episode")
    p.add_argument("path", type=Path, metavar="DATASET_OR_EPISODE")
    p.add_argument("--sequence", help="dataset sequence id <scene>/<key> (default: the first)")
    p.add_argument("--spawn", action="store_true", help="show it in a live rerun viewer")
    p.add_argument("--out", type=Path, help="the .rrd file to write")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> Path | None:
    """Record the dataset sequence or the episode; print where it went."""
    from etsim.envs.evaluation import EpisodeLog
    from etsim.viz.recording import write_episode_recording, write_sequence_recording

    path: Path = args.path
    if (path / MANIFEST).is_file():
        manifest = load_manifest(path)
        sequences = {s["id"]: s for s in manifest["sequences"]}
        if not sequences:
            raise EtsimError(f"{path / MANIFEST}: no sequences")
        seq_id = args.sequence or next(iter(sequences))
        if seq_id not in sequences:
            raise EtsimError(
                f"{path / MANIFEST}: --sequence {seq_id!r} is not a sequence id "
                f"(e.g. {', '.join(list(sequences)[:3])})"
            )
        entry = sequences[seq_id]
        out = args.out or (None if args.spawn else Path("out/view") / f"{seq_id.replace('/', '_')}.rrd")
        key = seq_id.split("/", 1)[1]
        written = write_sequence_recording(path / entry["file"], key, out, name=seq_id, spawn=args.spawn)
    elif (path.is_file() and path.suffix == ".npz") or (path / EPISODE_FILE).is_file():
        if args.sequence:
            raise EtsimError(f"{path}: --sequence applies to a dataset folder, this is an episode")
        npz = path if path.is_file() else path / EPISODE_FILE
        out = args.out or (None if args.spawn else npz.parent / "recording.rrd")
        try:
            log = EpisodeLog.load(npz)
        except EtsimError:
            raise
        except Exception as err:  # zipfile, zlib and numpy raise many kinds for a truncated or damaged file
            raise EtsimError(f"{npz}: not a readable episode log ({type(err).__name__}: {err})") from None
        written = write_episode_recording(log, out, spawn=args.spawn)
    else:
        raise EtsimError(
            f"{path}: neither a dataset folder (no {MANIFEST}) nor an episode folder (no {EPISODE_FILE})"
        )
    if written is not None:
        print(f"wrote {written}")
    return written
