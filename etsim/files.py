"""Atomic file writes: a reader never sees a half-written file, and a killed job leaves no debris.

Also the lock that keeps two runs (and a killed run's surviving workers) out of one output folder.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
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


def remove_temp_files(folder: str | os.PathLike) -> list[Path]:
    """Delete the temporary files :func:`atomic_path` left in ``folder`` when killed; return their paths.

    Only while no writer runs there (under :func:`run_lock`): a live writer's temporary file goes too.
    """
    removed = sorted(p for p in Path(folder).glob(".*.tmp*") if p.is_file())
    for p in removed:
        p.unlink()
    return removed


def partial_path(path: str | os.PathLike) -> Path:
    """Where a resumable writer keeps ``path`` while it is being written: ``.<name>.partial`` beside it."""
    path = Path(path)
    return path.with_name(f".{path.name}.partial")


@contextlib.contextmanager
def run_lock(path: str | os.PathLike) -> Iterator[Path]:
    """Hold the lock file ``path`` while a run writes into its folder; refuse while another holder lives.

    ``flock`` locks die with the processes that hold them, so a lock file left by a killed run is taken
    over at once. The run writes its PID into the file under an exclusive lock, then keeps the lock shared,
    so that its worker processes take it too (:func:`share_lock`): a rerun's exclusive lock is refused
    until the run and every one of its workers have exited. The descriptor is not inherited by children.
    """
    path = Path(path)
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            # flock converts by unlocking first: another run may take it in between, and then this one stops
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            raise EtsimError(_held_message(path, fd)) from None
        yield path
    finally:
        os.close(fd)


def share_lock(path: str | os.PathLike) -> bool:
    """Share the run's lock ``path`` until this process exits (a worker); False if a new run holds it."""
    fd = os.open(path, os.O_RDWR | os.O_CLOEXEC)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return False
    return True  # the descriptor stays open, and the lock held, for the life of the process


def _held_message(path: Path, fd: int) -> str:
    """Who holds the lock ``path``: the PID written there, and whether that run or only its workers live."""
    text = os.pread(fd, 32, 0).decode(errors="replace").strip()
    if not text.isdigit():
        return f"{path}: locked by another run writing into {path.parent}; wait for it to end"
    pid = int(text)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return (
            f"{path}: locked by the worker processes of PID {pid}, a run that has ended; "
            f"wait for them to exit, then run again"
        )
    except PermissionError:
        pass
    return f"{path}: locked by PID {pid}, another run writing into {path.parent}; wait for it or stop it"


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
