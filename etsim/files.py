"""Atomic file writes: a reader never sees a half-written file, and a killed job leaves no debris."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

#: The process's umask, read once at import (Python has no getter; setting and restoring it is the
#: idiom): ``mkstemp`` makes 0600 files, and a finished file gets the mode an ``open`` would have given.
_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``, on error delete it.

    The finished file has the mode ``open`` gives under the umask (0644 under 0022), not mkstemp's 0600,
    so datasets and runs written here are as readable to others as any other file. ``suffix`` ends the
    temporary name, for writers that choose a format by extension (OpenCV).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + suffix, dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_UMASK)
        os.replace(tmp_path, path)
    finally:
        tmp_path.unlink(missing_ok=True)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def partial_path(path: str | os.PathLike) -> Path:
    """Where a resumable writer keeps ``path`` while it is being written: ``.<name>.partial`` beside it."""
    path = Path(path)
    return path.with_name(f".{path.name}.partial")
