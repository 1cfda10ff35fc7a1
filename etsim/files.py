"""Atomic file writes: a reader never sees a half-written file, and a killed job leaves no debris."""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from etsim.errors import EtsimError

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
    if path.is_dir():  # named here: the rename onto it would name the temporary file
        raise IsADirectoryError(errno.EISDIR, "a folder, where a file goes", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + suffix, dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_UMASK)
        try:
            os.replace(tmp_path, path)
        except OSError as err:  # its filename is the temporary file's, which the user never named
            raise OSError(err.errno, err.strerror, str(path)) from None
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


def check_writable(path: str | os.PathLike, option: str) -> None:
    """Raise EtsimError naming ``option`` when a file cannot be written at ``path``, before any work.

    The path must not be a folder, and its nearest existing ancestor must be a folder this process may
    write in (the folders below it are made on writing).
    """
    path = Path(path)
    if path.is_dir():
        raise EtsimError(f"{option} {path}: a folder; give a file path in it")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise EtsimError(f"{option} {path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise EtsimError(f"{option} {path}: no permission to write in {parent}")


@contextlib.contextmanager
def naming_file(path: str | os.PathLike) -> Iterator[None]:
    """Re-raise an error of reading ``path`` as an EtsimError naming it.

    h5py reports a damaged file (a corrupted chunk or attribute header) as an OSError or RuntimeError
    that names no file; readers of HDF5 files run their reads under this.
    """
    try:
        yield
    except (OSError, RuntimeError) as err:
        raise EtsimError(f"{path}: unreadable, damaged or truncated HDF5 data ({err})") from None
