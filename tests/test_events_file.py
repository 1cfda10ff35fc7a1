"""DSEC-style event files: exact round trip, ms_to_idx and windows against brute force, errors, resume."""

from __future__ import annotations

import itertools

import h5py
import hdf5plugin
import numpy as np
import pytest

from etsim.errors import EtsimError
from etsim.events.events_file import EventFile, EventFileWriter
from etsim.events.types import EVENT_DTYPE, make_events

W, H = 64, 48
ATTRS = {"simulator": '{"threshold": 0.2}', "seed": 7, "contrast": 0.25, "noise": False}


def _events(
    rng: np.random.Generator, n: int, duration_us: int, gap: tuple[int, int] | None = None
) -> np.ndarray:
    """Sorted random events in [0, duration_us] (duplicate times included, one event at the very end)."""
    t = np.sort(rng.integers(0, duration_us, n))
    if gap is not None:
        t = t[(t < gap[0]) | (t >= gap[1])]
    t = np.append(t, duration_us)
    return make_events(rng.integers(0, W, len(t)), rng.integers(0, H, len(t)), t, rng.random(len(t)) < 0.5)


def _batches(
    rng: np.random.Generator, ev: np.ndarray, duration_us: int, n: int
) -> list[tuple[np.ndarray, int]]:
    """Split ``ev`` at random (empty batches included), each with a valid random ``t_until_us`` promise."""
    cuts = np.concatenate([[0], np.sort(rng.integers(0, len(ev) + 1, n - 1)), [len(ev)]])
    out = []
    for a, b in itertools.pairwise(cuts):
        next_t = int(ev["t"][b]) if b < len(ev) else duration_us
        low = max(int(ev["t"][b - 1]) - 3000, 0) if b > a else 0  # may lie below the batch's own last t
        out.append((ev[a:b], int(rng.integers(low, next_t + 1))))
    return out


def _write(path, batches, duration_us, *, job="job", chunk=1000, t_offset_us=0):
    with EventFileWriter(
        path, width=W, height=H, attrs=ATTRS, job=job, t_offset_us=t_offset_us, chunk_events=chunk
    ) as w:
        for ev, t_until in batches:
            w.append(ev, t_until)
        return w.close(duration_us)


def _contents(path) -> dict:
    """Every attribute and dataset in the file, by name."""
    out = {}
    with h5py.File(path) as f:
        out["/"] = dict(f.attrs)

        def visit(name, obj):
            out[name] = (obj.dtype, obj[()]) if isinstance(obj, h5py.Dataset) else dict(obj.attrs)

        f.visititems(visit)
    return out


def _assert_same_contents(a, b):
    ca, cb = _contents(a), _contents(b)
    assert ca.keys() == cb.keys()
    for name in ca:
        if isinstance(ca[name], tuple):
            assert ca[name][0] == cb[name][0], name
            np.testing.assert_array_equal(ca[name][1], cb[name][1], err_msg=name)
        else:
            assert ca[name] == cb[name], name


CASES = {
    # dense with a 9.5 ms hole (constant ms_to_idx across it), duration a whole number of ms
    "dense": dict(n=20000, duration_us=50_000, gap=(20_200, 29_700), batches=60),
    # sparse and long: ms_to_idx spans several of its chunks, t_until promises jump over empty stretches
    "sparse": dict(n=1500, duration_us=40_000_321, gap=None, batches=25),
}


@pytest.mark.parametrize("case", CASES)
def test_round_trip_ms_to_idx_and_windows(tmp_path, case):
    c = CASES[case]
    rng = np.random.default_rng(12)
    ev = _events(rng, c["n"], c["duration_us"], c["gap"])
    path = _write(tmp_path / "events.h5", _batches(rng, ev, c["duration_us"], c["batches"]), c["duration_us"])
    assert not list(tmp_path.glob(".*partial"))

    with h5py.File(path) as f:
        assert {k: f["events"][k].dtype for k in "xytp"} == {
            "x": np.uint16,
            "y": np.uint16,
            "t": np.int64,
            "p": np.uint8,
        }
        assert f["ms_to_idx"].dtype == np.uint64 and f["t_offset"].dtype == np.int64
        assert set(np.unique(f["events/p"][:])) <= {0, 1}
        ms_to_idx = f["ms_to_idx"][:]
        assert "resume" not in f
    n_ms = -(-c["duration_us"] // 1000) + 1
    truth = np.searchsorted(ev["t"], np.arange(n_ms) * 1000, side="left")
    np.testing.assert_array_equal(ms_to_idx, truth)

    with EventFile(path) as ef:
        got = ef.read_all()
        assert got.dtype == EVENT_DTYPE and np.array_equal(got, ev)
        assert (len(ef), ef.width, ef.height, ef.duration_us, ef.t_offset_us) == (
            len(ev),
            W,
            H,
            c["duration_us"],
            0,
        )
        assert ef.attrs == {**ATTRS, "job": "job"}
        d, t = c["duration_us"], ev["t"]
        windows = [(0, d), (0, d + 1), (-5000, 100), (-10, -1), (d, d + 5000), (d + 10, d + 20), (500, 500)]
        windows += [(900, 100), (1000, 3000), (999, 3001), (1001, 2999), (int(t[5]), int(t[300]))]
        windows += [(int(t[i]), int(t[i]) + 1) for i in (0, 7, len(t) // 2, len(t) - 1)]
        windows += [tuple(sorted(rng.integers(-2000, d + 2000, 2))) for _ in range(150)]
        windows += [(int(a), int(a) + int(rng.integers(1, 3000))) for a in rng.integers(0, d, 100)]
        for t0, t1 in windows:
            expected = ev[(t >= t0) & (t < t1)]
            window = ef.window(t0, t1)
            assert window.dtype == EVENT_DTYPE and np.array_equal(window, expected), (t0, t1)


def test_readable_the_dsec_way_with_plain_h5py(tmp_path):
    rng = np.random.default_rng(3)
    ev = _events(rng, 5000, 20_000)
    path = _write(tmp_path / "events.h5", _batches(rng, ev, 20_000, 10), 20_000, t_offset_us=1_234_567)
    with h5py.File(path, "r") as f:
        assert f["events/t"].id.get_create_plist().get_filter(0)[0] == hdf5plugin.BLOSC_ID
        t = f["events/t"][:]
        ms_to_idx = np.asarray(f["ms_to_idx"], dtype="int64")
        assert int(f["t_offset"][()]) == 1_234_567
        assert (f.attrs["width"], f.attrs["height"], f.attrs["duration_us"]) == (W, H, 20_000)
        # DSEC's EventSlicer: whole-millisecond windows straight from ms_to_idx
        i0, i1 = ms_to_idx[4], ms_to_idx[9]
        x = f["events/x"][i0:i1]
    np.testing.assert_array_equal(t, ev["t"])
    np.testing.assert_array_equal(t[i0:i1], ev["t"][(ev["t"] >= 4000) & (ev["t"] < 9000)])
    np.testing.assert_array_equal(x, ev["x"][i0:i1])


def _one(x=1, y=1, t=0):
    return make_events(np.array([x]), np.array([y]), np.array([t]), np.array([True]))


@pytest.mark.parametrize(
    ("batches", "match"),
    [
        (
            [(make_events(np.array([1, 2]), np.array([1, 1]), np.array([50, 40]), np.ones(2, bool)), 60)],
            "not sorted",
        ),
        ([(_one(t=100), 100), (_one(t=99), 200)], "before the last event written"),
        ([(_one(t=100), 500), (_one(t=400), 600)], "t_until_us=500"),
        ([(_one(t=-3), 0)], "t=-3 is negative"),
        ([(_one(x=W), 0)], f"x={W} outside"),
        ([(_one(x=-1), 0)], "x=-1 outside"),
        ([(_one(y=H), 0)], f"y={H} outside"),
        ([(np.zeros(3, dtype=np.float64), 0)], "EVENT_DTYPE.*float64"),
        ([(_one().astype([("x", "i4"), ("y", "i4"), ("t", "i8"), ("p", "?")]), 0)], "EVENT_DTYPE"),
        ([(_one()[None], 0)], "1-D"),
        ([([1, 2], 0)], "EVENT_DTYPE.*list"),
    ],
)
def test_bad_batches_are_rejected_and_leave_the_writer_intact(tmp_path, batches, match):
    with EventFileWriter(tmp_path / "e.h5", width=W, height=H, attrs={}, job="j") as w:
        for ev, t_until in batches[:-1]:
            w.append(ev, t_until)
        n = w.n_events
        with pytest.raises(EtsimError, match=match):
            w.append(*batches[-1])
        assert w.n_events == n
        w.append(_one(t=10_000), 10_000)
        w.close(10_000)
    assert len(EventFile(tmp_path / "e.h5")) == n + 1


def test_bad_writer_arguments(tmp_path):
    with pytest.raises(EtsimError, match="'width' is reserved"):
        EventFileWriter(tmp_path / "e.h5", width=W, height=H, attrs={"width": 3}, job="j")
    with pytest.raises(EtsimError, match="'params' must be a str"):
        EventFileWriter(tmp_path / "e.h5", width=W, height=H, attrs={"params": {"a": 1}}, job="j")
    with pytest.raises(EtsimError, match="height=0"):
        EventFileWriter(tmp_path / "e.h5", width=W, height=0, attrs={}, job="j")
    with EventFileWriter(tmp_path / "e.h5", width=W, height=H, attrs={}, job="j") as w:
        w.append(_one(t=5000), 5000)
        with pytest.raises(EtsimError, match="state name 'a/b'"):
            w.checkpoint({"a/b": np.zeros(1)})
        with pytest.raises(EtsimError, match="duration_us=4999 is before the last event"):
            w.close(4999)
        w.close(5000)
        with pytest.raises(EtsimError, match="already closed"):
            w.append(_one(t=6000), 6000)


def test_reader_errors_name_the_file_and_the_missing_part(tmp_path):
    with pytest.raises(EtsimError, match=r"missing\.h5 does not exist"):
        EventFile(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(EtsimError, match=r"text\.h5 is not an HDF5 file"):
        EventFile(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["events/x"] = np.zeros(3, np.uint16)
    with pytest.raises(EtsimError, match=r"other\.h5 is not an events file: dataset /events/y is missing"):
        EventFile(tmp_path / "other.h5")


def test_killed_run_resumes_to_the_same_file(tmp_path):
    rng = np.random.default_rng(5)
    ev = _events(rng, 8000, 30_000)
    batches = _batches(rng, ev, 30_000, 30)
    state = {"v": rng.random((4, 5)), "step": np.int64(11), "mask": rng.random(7) < 0.5}
    whole = _write(tmp_path / "whole" / "events.h5", batches, 30_000)

    out = tmp_path / "killed" / "events.h5"
    partial = out.parent / ".events.h5.partial"
    with pytest.raises(KeyboardInterrupt):
        with EventFileWriter(out, width=W, height=H, attrs=ATTRS, job="job", chunk_events=1000) as w:
            for ev_k, t_until in batches[:11]:
                w.append(ev_k, t_until)
            w.checkpoint(state)
            n_checkpoint = w.n_events
            for ev_k, t_until in batches[11:25]:  # written on, then lost in the kill
                w.append(ev_k, t_until)
            raise KeyboardInterrupt
    assert not out.exists() and sorted(p.name for p in partial.iterdir()) == ["000000.h5", "job.json"]
    with h5py.File(partial / "000000.h5") as f:
        assert f["t"].shape[0] == n_checkpoint  # the segment holds exactly the checkpoint's events

    w = EventFileWriter(out, width=W, height=H, attrs=ATTRS, job="job", chunk_events=1000)
    assert w.n_events == n_checkpoint == sum(len(b) for b, _ in batches[:11])
    assert w.resumed_state.keys() == state.keys()
    for name, value in state.items():
        assert w.resumed_state[name].dtype == value.dtype
        np.testing.assert_array_equal(w.resumed_state[name], value)
    for ev_k, t_until in batches[11:]:
        w.append(ev_k, t_until)
    w.close(30_000)
    assert not partial.exists()
    _assert_same_contents(out, whole)


def test_partial_of_another_job_or_without_checkpoint_starts_over(tmp_path):
    out = tmp_path / "events.h5"
    partial = tmp_path / ".events.h5.partial"
    w = EventFileWriter(out, width=W, height=H, attrs={}, job="a")
    w.append(_one(t=10), 20)
    w.checkpoint({"s": np.ones(2)})
    w.abort()
    w = EventFileWriter(out, width=W, height=H, attrs={}, job="b")
    assert w.resumed_state is None and w.n_events == 0
    w.append(_one(t=30), 40)
    w.abort()  # no checkpoint: nothing to resume from, so nothing is left
    assert not partial.exists()
    w = EventFileWriter(out, width=W, height=H, attrs={}, job="b")
    assert w.resumed_state is None and w.n_events == 0
    w.close(0)
    assert not partial.exists() and len(EventFile(out)) == 0 and EventFile(out).attrs["job"] == "b"


def _three_checkpoints(out):
    """A partial output of job "a" with checkpoints after 1, 2 and 3 events (state s = 1, 2, 3)."""
    w = EventFileWriter(out, width=W, height=H, attrs={}, job="a")
    for k in range(3):
        w.append(_one(t=10 * k, x=k), 10 * k + 5)
        w.checkpoint({"s": np.array(k + 1)})
    w.append(_one(t=100), 100)  # past the last checkpoint
    w.abort()


@pytest.mark.parametrize(
    ("damage", "resumes_at"),
    [
        ("truncate", 1),  # segment 1 cut short: unreadable
        ("garbage", 1),  # segment 1 overwritten
        ("x_off_sensor", 1),  # readable, but an event beyond the width
        ("count", 1),  # its n_events disagrees with its columns
        ("gap", 1),  # segment 1 missing: segment 2 cannot follow segment 0
        ("job_file", 0),  # the job record lost: another job's output
    ],
)
def test_a_resume_checks_each_segment_and_restarts_from_the_last_good_one(tmp_path, damage, resumes_at):
    out = tmp_path / "events.h5"
    partial = tmp_path / ".events.h5.partial"
    _three_checkpoints(out)
    seg = partial / "000001.h5"
    if damage == "truncate":
        seg.write_bytes(seg.read_bytes()[:600])
    elif damage == "garbage":
        seg.write_bytes(b"not hdf5" * 100)
    elif damage in ("x_off_sensor", "count"):
        with h5py.File(seg, "a") as f:
            if damage == "x_off_sensor":
                f["x"][0] = W
            else:
                f.attrs["n_events"] = 2
    elif damage == "gap":
        seg.unlink()
    else:
        (partial / "job.json").write_text("{}")
    w = EventFileWriter(out, width=W, height=H, attrs={}, job="a")
    assert w.checkpoints == resumes_at and w.n_events == resumes_at
    assert (w.resumed_state or {}).get("s") == (resumes_at or None)
    assert sorted(p.name for p in partial.glob("*.h5")) == [f"{k:06d}.h5" for k in range(resumes_at)]
    for k in range(resumes_at, 3):
        w.append(_one(t=10 * k, x=k), 10 * k + 5)
    w.close(40)
    np.testing.assert_array_equal(EventFile(out).read_all()["x"], [0, 1, 2])


def test_rollback_drops_later_checkpoints(tmp_path):
    out = tmp_path / "events.h5"
    _three_checkpoints(out)
    w = EventFileWriter(out, width=W, height=H, attrs={}, job="a")
    assert w.checkpoints == 3 and w.resumed_state["s"] == 3
    w.rollback(1)
    assert w.checkpoints == 1 and w.n_events == 1 and w.resumed_state["s"] == 1
    with pytest.raises(EtsimError, match=r"events\.h5: no checkpoint 2 to continue from \(it holds 1\)"):
        w.rollback(2)
    w.append(_one(t=50, x=9), 60)
    w.close(60)
    np.testing.assert_array_equal(EventFile(out).read_all()["x"], [0, 9])


def test_t_until_beyond_the_duration_and_empty_batches(tmp_path):
    """ms_to_idx ends at ceil(duration / 1000) even when a promise reached past it."""
    ev = make_events(np.array([1, 2, 3]), np.array([0, 0, 0]), np.array([0, 999, 1000]), np.ones(3, bool))
    path = _write(tmp_path / "e.h5", [(ev[:0], 0), (ev, 1000), (ev[:0], 9000)], 2500)
    with h5py.File(path) as f:
        np.testing.assert_array_equal(f["ms_to_idx"][:], [0, 2, 3, 3])
    with EventFile(path) as ef:
        assert np.array_equal(ef.window(999, 10_000), ev[1:]) and len(ef.window(1001, 10_000)) == 0


def test_same_input_gives_identical_files(tmp_path):
    rng = np.random.default_rng(9)
    ev = _events(rng, 6000, 25_000)
    batches = _batches(rng, ev, 25_000, 17)
    a = _write(tmp_path / "a" / "events.h5", batches, 25_000)
    b = _write(tmp_path / "b" / "events.h5", batches, 25_000)
    _assert_same_contents(a, b)
    assert a.read_bytes() == b.read_bytes()
