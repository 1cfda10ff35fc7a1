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

from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

import h5py
import hdf5plugin
import numpy as np

from etsim.errors import EtsimError
from etsim.events.types import EVENT_DTYPE
from etsim.files import naming_file
from etsim.segments import SegmentedWriter, SegmentFolder, check_not_partial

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


def _column_datasets(f: h5py.File | h5py.Group, chunk: int, **compression) -> list[h5py.Dataset]:
    """Empty resizable event columns ``x, y, t, p`` in ``f``."""
    return [
        f.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dtype, chunks=(chunk,), **compression)
        for name, dtype in _COLUMNS.items()
    ]


@dataclass(frozen=True)
class _Checkpoint:
    """What a finished segment ends with: the counts and times a resume continues from, and the state."""

    n_events: int  # events up to this checkpoint, over all segments
    last_t: int
    t_until: int
    state: dict[str, np.ndarray]


def _segment_checkpoint(path: Path, before: _Checkpoint, width: int, height: int) -> _Checkpoint:
    """Read finished segment ``path``, checked against the layout and the checkpoint before (ValueError)."""
    with h5py.File(path, "r") as f:
        n = int(f.attrs["n_events"])
        columns = {name: f[name][...] for name in _COLUMNS}
        if any(len(c) != n for c in columns.values()):
            raise ValueError(f"columns of {[len(c) for c in columns.values()]} events, not {n}")
        t = columns["t"]
        if n and (np.any(np.diff(t) < 0) or t[0] < max(before.last_t, before.t_until)):
            raise ValueError("event times out of order")
        if np.any(columns["x"] >= width) or np.any(columns["y"] >= height) or np.any(columns["p"] > 1):
            raise ValueError("an event off the sensor or with a polarity other than 0 or 1")
        t_until = int(f.attrs["t_until_us"])
        if t_until < before.t_until:
            raise ValueError("t_until_us earlier than the checkpoint before")
        state = {name: ds[...] for name, ds in f["state"].items()}
    return _Checkpoint(before.n_events + n, int(t[-1]) if n else before.last_t, t_until, state)


class EventFileWriter(SegmentedWriter):
    """Streams sorted events into a DSEC-style file at ``path``; ``close()`` writes the file whole.

    Memory holds at most about one chunk of events. Each ``checkpoint()`` finishes a segment of the
    partial output (:class:`etsim.segments.SegmentFolder`), so a killed run resumes exactly there
    whatever the moment of the kill; ``close()`` merges the segments into ``path`` atomically.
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
        """Open the partial output ``.<name>.partial/`` of ``job`` next to ``path``, resuming what it holds.

        Finished segments are read back and checked (counts, order, ranges) before they are trusted;
        the first that fails is dropped with every later one, and the run resumes before it.
        """
        self.path = Path(path)
        self.width, self.height = int(width), int(height)
        for name, side in (("width", self.width), ("height", self.height)):
            if not 0 < side <= _MAX_SIDE:
                raise EtsimError(f"events file {self.path}: {name}={side} must be in [1, {_MAX_SIDE}]")
        if chunk_events < 1:
            raise EtsimError(f"events file {self.path}: chunk_events={chunk_events} must be positive")
        _check_attrs(attrs)
        self._attrs, self._job, self._t_offset_us, self._chunk = (
            dict(attrs),
            job,
            int(t_offset_us),
            chunk_events,
        )
        self._segments = SegmentFolder(self.path, job)
        self._current: h5py.File | None = None
        self._events: _ChunkedColumns | None = None
        self._closed = False
        self._done = [_Checkpoint(0, 0, 0, {})]
        self._resume()

    def _read_segment(self, k: int) -> _Checkpoint:
        return _segment_checkpoint(self._segments.path(k), self._done[-1], self.width, self.height)

    def rollback(self, k: int) -> None:
        """Continue from checkpoint ``k`` (0: the start), dropping every later checkpoint and event."""
        super().rollback(k)
        self._last_t, self._t_until = self._done[-1].last_t, self._done[-1].t_until

    def _discard_current(self) -> None:
        super()._discard_current()
        self._events = None

    @property
    def resumed_state(self) -> dict[str, np.ndarray] | None:
        """The caller state of the checkpoint this writer continues from; None when it starts afresh."""
        return dict(self._done[-1].state) if self.checkpoints else None

    @property
    def n_events(self) -> int:
        """Events appended so far (on disk or buffered)."""
        return self._done[-1].n_events + (self._events.n if self._events is not None else 0)

    def _segment(self) -> _ChunkedColumns:
        """The columns of the segment being written, opened on first use."""
        if self._closed:
            raise EtsimError(f"events file writer for {self.path} is already closed")
        if self._events is None:
            self._current = self._segments.open_temp(self.checkpoints)
            self._events = _ChunkedColumns(_column_datasets(self._current, self._chunk), self._chunk)
        return self._events

    def append(self, events: np.ndarray, t_until_us: int) -> None:
        """Add a batch of :data:`EVENT_DTYPE` events sorted by ``t``, none earlier than any written before.

        ``t_until_us`` promises that no later batch holds an event with ``t < t_until_us``.
        """
        columns = self._segment()
        if not isinstance(events, np.ndarray) or events.dtype != EVENT_DTYPE or events.ndim != 1:
            got = (
                f"{events.dtype}, ndim {events.ndim}"
                if isinstance(events, np.ndarray)
                else type(events).__name__
            )
            raise EtsimError(f"events for {self.path} must be a 1-D EVENT_DTYPE array, got {got}")
        if len(events):
            self._check_batch(events)
        columns.add([events[name].astype(dtype) for name, dtype in _COLUMNS.items()])
        if len(events):
            self._last_t = int(events["t"][-1])
        self._t_until = max(self._t_until, int(t_until_us))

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
        """Finish the current segment with ``state`` (named arrays): a killed run resumes exactly here."""
        for name in state:
            if not isinstance(name, str) or not name or "/" in name or name == ".":
                raise EtsimError(f"checkpoint state name {name!r} for {self.path} must be a plain HDF5 name")
        columns = self._segment()
        columns.flush()
        f = self._current
        group = f.create_group("state")
        for name, value in state.items():
            group.create_dataset(name, data=np.asarray(value))
        f.attrs.update(n_events=columns.n, t_until_us=self._t_until)
        f.close()
        self._segments.commit(self.checkpoints)
        self._done.append(
            _Checkpoint(
                self.n_events, self._last_t, self._t_until, {k: np.asarray(v) for k, v in state.items()}
            )
        )
        self._current, self._events = None, None

    def close(self, duration_us: int) -> Path:
        """Merge the segments into ``path``, ``ms_to_idx`` up to ``ceil(duration_us / 1000)``, atomically."""
        columns = self._segment()
        duration_us = int(duration_us)
        if duration_us < self._last_t:
            raise EtsimError(
                f"events file {self.path}: duration_us={duration_us} "
                f"is before the last event (t={self._last_t})"
            )
        columns.flush()
        sources = self._merge_sources()
        with self._segments.merged() as tmp, h5py.File(tmp, "w") as f:
            events = _ChunkedColumns(
                _column_datasets(f.create_group("events"), self._chunk, **_COMPRESSION), self._chunk
            )
            ms_ds = f.create_dataset(
                "ms_to_idx",
                shape=(0,),
                maxshape=(None,),
                dtype=np.uint64,
                chunks=(_MS_CHUNK,),
                **_COMPRESSION,
            )
            ms = _ChunkedColumns([ms_ds], _MS_CHUNK)
            for source in sources:
                with h5py.File(source, "r") as seg:
                    n_seg = seg["t"].shape[0]
                    for i0 in range(0, n_seg, self._chunk):
                        block = [seg[name][i0 : i0 + self._chunk] for name in _COLUMNS]
                        t = block[2]
                        # ms_to_idx[ms]: the first event with t >= ms * 1000, final once an event reaches it
                        m = np.arange(ms.n, int(t[-1]) // 1000 + 1, dtype=np.int64)
                        ms.add([(events.n + np.searchsorted(t, m * 1000, side="left")).astype(np.uint64)])
                        events.add(block)
            last_ms = -(-duration_us // 1000)
            ms.add([np.full(max(last_ms + 1 - ms.n, 0), events.n, np.uint64)])
            events.flush()
            ms.flush()
            f.create_dataset("t_offset", data=np.int64(self._t_offset_us))
            f.attrs.update(width=self.width, height=self.height, job=self._job, **self._attrs)
            f.attrs["duration_us"] = duration_us
        self._closed = True
        return self.path

    def __enter__(self) -> EventFileWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.abort()  # a no-op after close(); otherwise the partial output stays for a resume


class EventFile:
    """Read-only access to a DSEC-style events file; ``window()`` reads a time slice in O(1) via ms_to_idx."""

    def __init__(self, path: Path, group: str = "/") -> None:
        """Open the layout at ``group`` of ``path`` (the root, or e.g. ``right`` in a dataset scene file).

        Raise EtsimError if the file is missing, not HDF5, damaged or lacks part of the layout.
        """
        self.path = Path(path)
        check_not_partial(self.path, "etsim events` or `etsim simulate")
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
