"""DSEC-style HDF5 event files: streamed to disk in chunks, atomic, resumable, sliced in O(1) by time.

Layout (DSEC / E-RAFT compatible): ``/events/x``, ``/events/y`` uint16, ``/events/t`` int64 µs from the
stream start, ``/events/p`` uint8 (0 = OFF, 1 = ON), all 1-D, chunked and Blosc-compressed;
``/ms_to_idx`` uint64 with ``ms_to_idx[ms]`` the first index ``i`` where ``t[i] >= ms * 1000``, for
``ms = 0 .. ceil(duration_us / 1000)``; ``/t_offset`` int64 scalar, the stream start's sim time in µs.
The stream starts at its first frame: ``t`` counts µs from that frame, ``t + t_offset`` is the sim time
in µs, and ``duration_us`` is the span from the first frame to the last. ``etsim simulate`` and the
frames of ``etsim render`` start at sim time 0 (``t_offset`` 0); ``etsim events`` on frames that start
later stores the first frame's time in ``t_offset``.
Root attributes: ``width``, ``height``, ``duration_us``, ``job`` and the caller's own attributes.
Read with h5py after ``import hdf5plugin`` (the Blosc filter).
"""

from __future__ import annotations

import os
from pathlib import Path
from types import TracebackType

import h5py
import hdf5plugin
import numpy as np

from etsim.errors import EtsimError
from etsim.events.types import EVENT_DTYPE
from etsim.files import naming_file, partial_path

_COMPRESSION = hdf5plugin.Blosc(cname="lz4", clevel=5, shuffle=hdf5plugin.Blosc.SHUFFLE)
#: On-disk dtype of each event column.
_COLUMNS = {"x": np.uint16, "y": np.uint16, "t": np.int64, "p": np.uint8}
#: ms_to_idx entries per chunk: small, so that reading one entry decompresses little.
_MS_CHUNK = 1 << 14
#: Root attributes the file layout owns; caller attributes may not use these names.
_RESERVED_ATTRS = ("width", "height", "duration_us", "job")
_MAX_SIDE = 1 << 15  # EVENT_DTYPE stores x and y as int16


class _ChunkedColumns:
    """Equal-length columns appended to resizable 1-D datasets, buffered so that writes cover whole chunks."""

    def __init__(self, datasets: list[h5py.Dataset], chunk: int) -> None:
        self._datasets = datasets
        self._chunk = chunk
        self._pending: list[list[np.ndarray]] = []
        self.n_written = datasets[0].shape[0]
        self.n_pending = 0

    @property
    def n(self) -> int:
        """Rows appended so far, on disk or buffered."""
        return self.n_written + self.n_pending

    def add(self, columns: list[np.ndarray]) -> None:
        """Buffer one batch of rows; write the whole chunks once a chunk's worth is buffered."""
        if len(columns[0]) == 0:
            return
        self._pending.append(columns)
        self.n_pending += len(columns[0])
        if self.n_pending >= self._chunk:
            self.flush(whole_chunks=True)

    def flush(self, *, whole_chunks: bool = False) -> None:
        """Write the buffered rows, or with ``whole_chunks`` only those up to the last chunk boundary."""
        end = self.n // self._chunk * self._chunk if whole_chunks else self.n
        k = end - self.n_written
        if k <= 0:
            return
        columns = [np.concatenate(c) for c in zip(*self._pending, strict=True)]
        for ds, values in zip(self._datasets, columns, strict=True):
            ds.resize((end,))
            ds[self.n_written : end] = values[:k]
        self._pending = [[c[k:] for c in columns]] if k < len(columns[0]) else []
        self.n_pending -= k
        self.n_written = end

    def truncate(self, n: int) -> None:
        """Flush, then cut every dataset back to its first ``n`` rows."""
        self.flush()
        for ds in self._datasets:
            ds.resize((n,))
        self.n_written = n


def _check_attrs(attrs: dict) -> None:
    """Reject caller attributes that would clash with the layout or that h5py cannot store as scalars."""
    for key, value in attrs.items():
        if key in _RESERVED_ATTRS:
            raise EtsimError(
                f"events file attribute {key!r} is reserved (reserved: {', '.join(_RESERVED_ATTRS)})"
            )
        if not isinstance(value, str | int | float | bool | np.generic):
            raise EtsimError(
                f"events file attribute {key!r} must be a str, int, float or bool, got {type(value).__name__}"
            )


def _create(
    partial: Path, *, width: int, height: int, attrs: dict, job: str, t_offset_us: int, chunk: int
) -> h5py.File:
    """Create an empty partial events file with the full layout."""
    f = h5py.File(partial, "w")
    events = f.create_group("events")
    for name, dtype in _COLUMNS.items():
        events.create_dataset(
            name, shape=(0,), maxshape=(None,), dtype=dtype, chunks=(chunk,), **_COMPRESSION
        )
    f.create_dataset(
        "ms_to_idx", shape=(0,), maxshape=(None,), dtype=np.uint64, chunks=(_MS_CHUNK,), **_COMPRESSION
    )
    f.create_dataset("t_offset", data=np.int64(t_offset_us))
    f.attrs.update(width=width, height=height, job=job, **attrs)
    return f


def _reopen(partial: Path, job: str) -> h5py.File | None:
    """Reopen a partial file of the same ``job`` that holds a complete checkpoint, else delete it."""
    if not partial.exists():
        return None
    try:
        f = h5py.File(partial, "a")
    except OSError:  # a file killed mid-write may be unreadable: start over
        partial.unlink()
        return None
    try:
        resume = f.get("resume")
        # "n_events" is written last: a checkpoint killed half-way has none and is not resumed.
        if f.attrs.get("job") == job and resume is not None and "n_events" in resume.attrs:
            n = int(resume.attrs["n_events"])
            if all(f["events"][name].shape[0] >= n for name in _COLUMNS):
                return f
    except (OSError, KeyError):
        pass
    f.close()
    partial.unlink()
    return None


class EventFileWriter:
    """Streams sorted events into a DSEC-style file at ``path`` via a partial file; ``close()`` moves it in.

    Memory holds at most about one chunk of events; ``checkpoint()`` makes the partial file resumable.
    """

    def __init__(
        self,
        path: Path,
        *,
        width: int,
        height: int,
        attrs: dict,
        job: str,
        t_offset_us: int = 0,
        chunk_events: int = 1 << 18,
    ) -> None:
        """Create ``.<name>.partial`` next to ``path``, or resume one of the same ``job``."""
        self.path = Path(path)
        self.width, self.height = int(width), int(height)
        for name, side in (("width", self.width), ("height", self.height)):
            if not 0 < side <= _MAX_SIDE:
                raise EtsimError(f"events file {self.path}: {name}={side} must be in [1, {_MAX_SIDE}]")
        if chunk_events < 1:
            raise EtsimError(f"events file {self.path}: chunk_events={chunk_events} must be positive")
        _check_attrs(attrs)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._partial = partial_path(self.path)
        self._resumed_state: dict[str, np.ndarray] | None = None
        self._t_until = 0  # largest t_until_us promised so far
        self._last_t = 0  # largest event t so far
        f = _reopen(self._partial, job)
        if f is None:
            f = _create(
                self._partial,
                width=self.width,
                height=self.height,
                attrs=attrs,
                job=job,
                t_offset_us=int(t_offset_us),
                chunk=chunk_events,
            )
        self._f: h5py.File | None = f
        self._events = _ChunkedColumns([f["events"][name] for name in _COLUMNS], chunk_events)
        self._ms = _ChunkedColumns([f["ms_to_idx"]], _MS_CHUNK)
        if "resume" in f:
            self._restore(f["resume"])
        else:
            self._ms.add([np.zeros(1, np.uint64)])  # no event has t < 0: ms_to_idx[0] = 0 is final

    def _restore(self, resume: h5py.Group) -> None:
        """Cut the datasets back to the checkpoint in ``resume`` and load its caller state."""
        n = int(resume.attrs["n_events"])
        self._events.truncate(n)
        self._t_until = int(resume.attrs["t_until_us"])
        self._last_t = int(self._f["events/t"][n - 1]) if n else 0
        self._ms.truncate(max(self._t_until, self._last_t) // 1000 + 1)
        self._resumed_state = {name: ds[...] for name, ds in resume.items()}

    @property
    def resumed_state(self) -> dict[str, np.ndarray] | None:
        """The caller state of the checkpoint this writer resumed from; None when it started fresh."""
        return self._resumed_state

    @property
    def n_events(self) -> int:
        """Events appended so far (on disk or buffered)."""
        return self._events.n

    def _file(self) -> h5py.File:
        if self._f is None:
            raise EtsimError(f"events file writer for {self.path} is already closed")
        return self._f

    def append(self, events: np.ndarray, t_until_us: int) -> None:
        """Add a batch of :data:`EVENT_DTYPE` events sorted by ``t``, none earlier than any written before.

        ``t_until_us`` promises that no later batch holds an event with ``t < t_until_us``; it makes the
        ``ms_to_idx`` entries up to it final.
        """
        self._file()
        if not isinstance(events, np.ndarray) or events.dtype != EVENT_DTYPE or events.ndim != 1:
            got = (
                f"{events.dtype}, ndim {events.ndim}"
                if isinstance(events, np.ndarray)
                else type(events).__name__
            )
            raise EtsimError(f"events for {self.path} must be a 1-D EVENT_DTYPE array, got {got}")
        t = events["t"]
        if len(events):
            self._check_batch(events)
        n_before = self._events.n
        self._events.add([events[name].astype(dtype) for name, dtype in _COLUMNS.items()])
        if len(events):
            self._last_t = int(t[-1])
        self._t_until = max(self._t_until, int(t_until_us))
        ms = np.arange(self._ms.n, max(self._t_until, self._last_t) // 1000 + 1, dtype=np.int64)
        self._ms.add([(n_before + np.searchsorted(t, ms * 1000, side="left")).astype(np.uint64)])

    def _check_batch(self, events: np.ndarray) -> None:
        """Raise EtsimError naming the first event that is unsorted, too early or off the sensor."""
        t = events["t"]
        unsorted = np.flatnonzero(np.diff(t) < 0)
        if len(unsorted):
            i = int(unsorted[0])
            raise EtsimError(
                f"events for {self.path} are not sorted by t: t[{i}]={t[i]} > t[{i + 1}]={t[i + 1]}"
            )
        if t[0] < 0:
            raise EtsimError(f"events for {self.path}: t={t[0]} is negative (t is µs from the stream start)")
        if t[0] < self._last_t:
            raise EtsimError(
                f"events for {self.path}: batch starts at t={t[0]}, "
                f"before the last event written (t={self._last_t})"
            )
        if t[0] < self._t_until:
            raise EtsimError(
                f"events for {self.path}: batch starts at t={t[0]}, "
                f"before the promised t_until_us={self._t_until}"
            )
        for name, side in (("x", self.width), ("y", self.height)):
            v = events[name]
            bad = np.flatnonzero((v < 0) | (v >= side))
            if len(bad):
                i = int(bad[0])
                raise EtsimError(f"events for {self.path}: event {i} has {name}={v[i]} outside [0, {side})")

    def checkpoint(self, state: dict[str, np.ndarray]) -> None:
        """Flush everything and store ``state`` (named arrays) so that a killed run resumes exactly here."""
        f = self._file()
        for name in state:
            if not isinstance(name, str) or not name or "/" in name or name == ".":
                raise EtsimError(f"checkpoint state name {name!r} for {self.path} must be a plain HDF5 name")
        self._events.flush()
        self._ms.flush()
        if "resume" in f:
            del f["resume"]
        resume = f.create_group("resume")
        for name, value in state.items():
            resume.create_dataset(name, data=np.asarray(value))
        resume.attrs["t_until_us"] = self._t_until
        resume.attrs["n_events"] = self._events.n  # last: marks the checkpoint complete
        f.flush()

    def close(self, duration_us: int) -> Path:
        """Finish ``ms_to_idx`` up to ``ceil(duration_us / 1000)``, then move the partial onto ``path``."""
        f = self._file()
        duration_us = int(duration_us)
        if duration_us < self._last_t:
            raise EtsimError(
                f"events file {self.path}: duration_us={duration_us} "
                f"is before the last event (t={self._last_t})"
            )
        last_ms = -(-duration_us // 1000)
        n = self._events.n
        self._ms.add([np.full(max(last_ms + 1 - self._ms.n, 0), n, np.uint64)])
        self._events.flush()
        self._ms.truncate(last_ms + 1)  # a t_until_us beyond the duration made entries past the end
        if "resume" in f:
            del f["resume"]
        f.attrs["duration_us"] = duration_us
        f.close()
        self._f = None
        os.replace(self._partial, self.path)
        return self.path

    def abort(self) -> None:
        """Close the partial file without finishing it, so that a later writer of the same job resumes it."""
        if self._f is not None:
            self._f.close()
            self._f = None

    def __enter__(self) -> EventFileWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.abort()  # a no-op after close(); otherwise the partial file stays for a resume


class EventFile:
    """Read-only access to a DSEC-style events file; ``window()`` reads a time slice in O(1) via ms_to_idx."""

    def __init__(self, path: Path, group: str = "/") -> None:
        """Open the layout at ``group`` of ``path`` (the root, or e.g. ``right`` in a dataset scene file).

        Raise EtsimError if the file is missing, not HDF5, damaged or lacks part of the layout.
        """
        self.path = Path(path)
        if not self.path.is_file():
            raise EtsimError(f"events file {self.path} does not exist")
        try:
            self._f = h5py.File(self.path, "r")
        except OSError as e:
            raise EtsimError(f"events file {self.path} is not an HDF5 file ({e})") from e
        try:
            with naming_file(self.path):
                self._open_layout(group)
        except EtsimError:
            self._f.close()
            raise

    def _open_layout(self, group: str) -> None:
        """Check the layout at ``group`` and read its attributes."""
        where = f"{self.path}:{group}" if group not in ("", "/") else str(self.path)
        if group not in ("", "/") and group not in self._f:
            raise EtsimError(f"{self.path} has no group /{group} of events")
        f = self._f if group in ("", "/") else self._f[group]
        for name in [*(f"events/{c}" for c in _COLUMNS), "ms_to_idx", "t_offset"]:
            if name not in f:
                raise EtsimError(f"{where} is not an events file: dataset /{name} is missing")
        if "job" in f.attrs and "duration_us" not in f.attrs:  # the writer adds duration_us on closing
            raise EtsimError(
                f"{where} is unfinished: the partial file of a killed or running writer (rerun the "
                "command that writes it to finish it)"
            )
        for name in ("width", "height", "duration_us"):
            if name not in f.attrs:
                raise EtsimError(f"{where} is not an events file: attribute {name!r} is missing")
        self._columns = {c: f[f"events/{c}"] for c in _COLUMNS}
        lengths = {c: ds.shape[0] for c, ds in self._columns.items()}
        if len(set(lengths.values())) != 1:
            raise EtsimError(f"events file {where}: /events columns differ in length: {lengths}")
        self._ms_to_idx = f["ms_to_idx"]
        self._n = lengths["t"]
        self.width = int(f.attrs["width"])
        self.height = int(f.attrs["height"])
        self.duration_us = int(f.attrs["duration_us"])
        self.t_offset_us = int(f["t_offset"][()])
        #: The attributes other than width, height and duration_us: the job and the caller's own.
        self.attrs = {
            k: v.item() if isinstance(v, np.generic) else v
            for k, v in f.attrs.items()
            if k not in ("width", "height", "duration_us")
        }

    def __len__(self) -> int:
        return self._n

    def _index(self, ms: int) -> int:
        """``ms_to_idx[ms]``, continued by 0 before the start and by the event count past the end."""
        if ms <= 0:
            return 0
        if ms >= self._ms_to_idx.shape[0]:
            return self._n
        with naming_file(self.path):
            return int(self._ms_to_idx[ms])

    def _read(self, i0: int, i1: int, t: np.ndarray | None = None) -> np.ndarray:
        """Events ``i0 .. i1 - 1`` as :data:`EVENT_DTYPE` (``t`` given if already read)."""
        out = np.empty(i1 - i0, dtype=EVENT_DTYPE)
        with naming_file(self.path):
            for name, ds in self._columns.items():
                out[name] = t if name == "t" and t is not None else ds[i0:i1]
        return out

    def window(self, t0_us: int, t1_us: int) -> np.ndarray:
        """Events with ``t0_us <= t < t1_us``, reading only the ms_to_idx-bounded slice around the window."""
        t0, t1 = int(t0_us), int(t1_us)
        if t1 <= t0:
            return np.empty(0, dtype=EVENT_DTYPE)
        lo, hi = self._index(t0 // 1000), self._index(-(-t1 // 1000))
        with naming_file(self.path):
            t = self._columns["t"][lo:hi]
        i0, i1 = np.searchsorted(t, [t0, t1], side="left")
        return self._read(lo + int(i0), lo + int(i1), t[i0:i1])

    def read_all(self) -> np.ndarray:
        """Every event in the file as :data:`EVENT_DTYPE`."""
        return self._read(0, self._n)

    def close(self) -> None:
        """Close the underlying HDF5 file."""
        self._f.close()

    def __enter__(self) -> EventFile:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
