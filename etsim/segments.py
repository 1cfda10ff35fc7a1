"""A resumable writer's unfinished output: a folder of checkpoint segments, each written whole, renamed in.

HDF5 is not crash-safe: a process killed between two flushes can leave a file whose chunk index points
at space the library freed and reused after the last flush, so a file that is written on after a
checkpoint cannot be trusted back to that checkpoint. A writer therefore keeps each stretch between two
checkpoints in a file of its own: it writes the stretch under a temporary name and renames it into
``.<name>.partial/`` when the checkpoint is taken, and never opens a finished segment for writing
again. Finishing the output merges the segments into one file, atomically, and removes the folder.
"""

from __future__ import annotations

import abc
import contextlib
import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import h5py

from etsim.errors import EtsimError
from etsim.files import partial_path, write_text_atomic

_JOB_FILE = "job.json"


def _fsync(path: Path) -> None:
    """Flush ``path`` (a file or a folder) to the disk, so that a rename after it survives a power cut."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def check_not_partial(path: Path, command: str) -> None:
    """Raise EtsimError when ``path`` is, or lies in, a writer's unfinished output (``.NAME.partial/``)."""
    path = Path(path)
    if any(p.name.startswith(".") and p.name.endswith(".partial") for p in (path, path.parent)):
        raise EtsimError(
            f"{path}: unfinished, the partial output of a killed or running `{command}` "
            "(rerun it with the same options to finish the file)"
        )


class SegmentFolder:
    """The checkpoint segments of one output file of one job, in ``.<name>.partial/`` beside it.

    Opening the folder of another job (or anything else at that path) removes it: a partial output is
    resumed only by the job that wrote it.
    """

    def __init__(self, target: Path, job: str) -> None:
        self.target = Path(target)
        self.folder = partial_path(self.target)
        self.job = job
        if not self._holds_job():
            self.remove()
            self.folder.mkdir(parents=True)
            write_text_atomic(self.folder / _JOB_FILE, json.dumps({"job": job}))
        for stale in self.folder.glob(".*.tmp"):  # a stretch or a merge the last run did not finish
            stale.unlink()

    def _holds_job(self) -> bool:
        try:
            return json.loads((self.folder / _JOB_FILE).read_text())["job"] == self.job
        except (OSError, ValueError, KeyError, TypeError):
            return False

    def path(self, k: int) -> Path:
        """Where finished segment ``k`` (0-based: the stretch up to checkpoint ``k + 1``) lies."""
        return self.folder / f"{k:06d}.h5"

    def temp_path(self, k: int) -> Path:
        """Where segment ``k`` is written until its checkpoint renames it in."""
        return self.folder / f".{k:06d}.h5.tmp"

    def count(self) -> int:
        """The number of finished segments, counted from 0 up to the first gap."""
        k = 0
        while self.path(k).is_file():
            k += 1
        return k

    def commit(self, k: int) -> Path:
        """Make segment ``k`` final: flush its temporary file to the disk and rename it in."""
        tmp, final = self.temp_path(k), self.path(k)
        _fsync(tmp)
        os.replace(tmp, final)
        _fsync(self.folder)
        return final

    @contextlib.contextmanager
    def merged(self) -> Iterator[Path]:
        """Yield where to write the output; on success rename it onto the target and remove the folder.

        The file is written inside the folder, so that a run killed while merging leaves no debris
        beside the target: the folder's next writer clears it.
        """
        tmp = self.folder / ".merged.tmp"
        tmp.unlink(missing_ok=True)
        yield tmp
        _fsync(tmp)
        os.replace(tmp, self.target)
        _fsync(self.target.parent)
        self.remove()

    def open_temp(self, k: int) -> h5py.File:
        """Segment ``k``'s temporary file, created empty for writing."""
        return h5py.File(self.temp_path(k), "w")

    def discard_temp(self, f: h5py.File | None, k: int) -> None:
        """Close and delete segment ``k``'s unfinished temporary file ``f`` (None: nothing open)."""
        if f is not None:
            f.close()
            self.temp_path(k).unlink(missing_ok=True)

    def drop_from(self, k: int) -> None:
        """Delete segment ``k`` and every later one, finished or not (to resume at checkpoint ``k``)."""
        for path in self.folder.glob("*.h5"):
            if path.stem.isdigit() and int(path.stem) >= k:
                path.unlink()
        for path in self.folder.glob(".*.tmp"):
            path.unlink()

    def remove(self) -> None:
        """Delete the folder and everything in it (or whatever else lies at its path)."""
        if self.folder.is_dir() and not self.folder.is_symlink():
            shutil.rmtree(self.folder)
        else:
            self.folder.unlink(missing_ok=True)


class SegmentedWriter(abc.ABC):
    """What the resumable writers share: reading their checkpoints back, rolling back, closing unfinished.

    A subclass keeps its :class:`SegmentFolder` in ``_segments``, one entry per checkpoint (the start
    first) in ``_done``, the open temporary file of the segment being written in ``_current``, and reads
    a finished segment back in ``_read_segment``.
    """

    _segments: SegmentFolder
    _done: list
    _current: h5py.File | None
    _closed: bool

    @property
    def checkpoints(self) -> int:
        """Checkpoints the partial output holds (after a rollback, those it kept)."""
        return len(self._done) - 1

    @abc.abstractmethod
    def _read_segment(self, k: int) -> object:
        """Finished segment ``k``'s entry for ``_done``, checked against the layout (ValueError if off)."""

    def _resume(self) -> None:
        """Keep the finished segments that read back whole, up to the first that does not; drop the rest."""
        for k in range(self._segments.count()):
            try:
                self._done.append(self._read_segment(k))
            except (OSError, KeyError, ValueError):  # unreadable or inconsistent: redo from the one before
                break
        self.rollback(self.checkpoints)

    def rollback(self, k: int) -> None:
        """Continue from checkpoint ``k`` (0: the start), dropping every later one and what it holds."""
        if not 0 <= k <= self.checkpoints:
            raise EtsimError(
                f"{self._segments.target}: no checkpoint {k} to continue from (it holds {self.checkpoints})"
            )
        self._discard_current()
        self._segments.drop_from(k)
        del self._done[k + 1 :]

    def _discard_current(self) -> None:
        """Drop the segment being written (what it holds is past the last checkpoint)."""
        self._segments.discard_temp(self._current, self.checkpoints)
        self._current = None

    def _merge_sources(self) -> list[Path]:
        """The finished segments and the one being written (closed now), in order: what the output merges."""
        if self._current is not None:
            self._current.close()
            self._current = None
        return [
            *(self._segments.path(k) for k in range(self.checkpoints)),
            self._segments.temp_path(self.checkpoints),
        ]

    def abort(self) -> None:
        """Close without finishing: the partial output stays for a resume, unless it holds no checkpoint."""
        if self._closed:
            return
        self._discard_current()
        if not self.checkpoints:
            self._segments.remove()
        self._closed = True

    def discard(self) -> None:
        """Close and delete the partial output: the next writer of the job starts afresh."""
        self.abort()
        self._segments.remove()
