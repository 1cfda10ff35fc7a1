"""Bad input to every command ends in one line naming the option or file and its value, exit status 2."""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import sys

import h5py
import hdf5plugin
import numpy as np
import pytest

from etsim.cli.main import main
from etsim.errors import EtsimError
from etsim.events import from_frames
from etsim.events.config import load_event_config
from etsim.events.events_file import EventFile, EventFileWriter
from etsim.events.pixel_model import EventSimulator
from etsim.events.simulate import camera_seeds
from etsim.events.types import EVENT_DTYPE, make_events, to_us
from etsim.files import partial_path

H, W = 6, 8
HEAVY = ("torch", "mujoco", "numba", "cv2", "h5py", "gymnasium", "numpy", "pydantic")


def write_frames_file(path, t, *, gray=None, attrs=None):
    """A frames.h5 of ``etsim render``'s layout: a bright bar moving one pixel per frame."""
    t = np.asarray(t, dtype=np.float64)
    if gray is None:
        gray = np.full((len(t), H, W), 0.2, np.float32)
        for i in range(len(t)):
            gray[i, :, i % W] = 0.8
    with h5py.File(path, "w") as f:
        f.create_dataset("t", data=t)
        f.create_dataset(
            "gray", data=gray, maxshape=(None, H, W), chunks=(1, H, W), **hdf5plugin.Blosc(cname="lz4")
        )
        f.create_dataset("depth", data=np.ones_like(gray))
        f.create_dataset("T_wc", data=np.tile(np.eye(4), (len(t), 1, 1)))
        f.create_dataset("K", data=np.eye(3))
        f.attrs.update(width=W, height=H, rate=1000.0, seed=0, scene="bar", job="{}", **(attrs or {}))
    return path


def flip_byte(path, offset):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


def flip_attribute_header(path, name):
    """Flip the version byte of attribute ``name``'s header message (8 bytes before its stored name)."""
    flip_byte(path, path.read_bytes().index(name.encode() + b"\0") - 8)


def one_error_line(capsys, *parts):
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1 and err.startswith("etsim: error: "), err
    for part in parts:
        assert part in err, err
    return err


def usage_error(capsys, argv, *parts):
    """argparse's refusal: usage and one error line, status 2."""
    with pytest.raises(SystemExit) as exited:
        main(argv)
    err = capsys.readouterr().err
    assert exited.value.code == 2 and "Traceback" not in err, err
    for part in parts:
        assert part in err, err


def test_a_usage_error_imports_nothing_heavy():
    """Parsing happens before torch, mujoco, numba, cv2, h5py, gymnasium or even numpy is imported."""
    code = (
        "import sys\n"
        "from etsim.cli.main import main\n"
        "try:\n"
        "    main(['render', 'office', '--seconds', '1', '--out', 'o', '--bogus'])\n"
        "except SystemExit as e:\n"
        f"    print(e.code, [m for m in {HEAVY!r} if m in sys.modules])\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.stdout.split("\n")[0] == "2 []", run.stdout + run.stderr
    assert "unrecognized arguments: --bogus" in run.stderr


def test_the_parsers_defaults_are_the_libraries_constants():
    import agents
    from etsim.cli import defaults
    from etsim.envs import evaluation
    from etsim.scene import library
    from etsim.train import recipe

    assert defaults.DEFAULT_SCENE == library.DEFAULT_SCENE
    assert defaults.AGENT_NAMES == agents.AGENT_NAMES
    assert defaults.IMAGE_RATE_HZ == evaluation.IMAGE_RATE_HZ
    assert defaults.TRAIN_OUT == recipe.DEFAULT_OUT


@pytest.mark.parametrize("gym_first", [False, True])
def test_envs_are_registered_whichever_of_etsim_and_gymnasium_comes_first(gym_first):
    imports = "import gymnasium, etsim" if gym_first else "import etsim, gymnasium"
    code = f"{imports}\nprint(sorted(k for k in gymnasium.registry if k.startswith('etsim/')))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.stdout.strip() == "['etsim/EventVO-v0', 'etsim/EventVOStereo-v0']", run.stderr


@pytest.mark.parametrize(
    ("argv", "parts"),
    [
        (
            ["render", "office", "--seconds", "1", "--rate", "1e12"],
            ["--seconds 1 --rate 1e+12", "1e+12 ticks"],
        ),
        (["render", "office", "--seconds", "1e300", "--rate", "1000"], ["--seconds 1e+300 --rate 1000"]),
        (
            ["simulate", "office", "--seconds", "2", "--tracking-rate", "1e12"],
            ["--seconds 2 --tracking-rate 1e+12", "2e+12 ticks"],
        ),
    ],
)
def test_runs_beyond_the_tick_cap_are_refused_before_any_work(tmp_path, capsys, argv, parts):
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    one_error_line(capsys, *parts, "over the cap of 10,000,000 per run")
    assert not out.exists()


def test_seeds_beyond_int64_and_negative_are_usage_errors(tmp_path, capsys):
    out = tmp_path / "s.yaml"
    for seed in (str(2**63), "100000000000000000000", "-3"):
        usage_error(capsys, ["scene", "generate", "--seed", seed, "--out", str(out)], "argument --seed")
        usage_error(
            capsys,
            ["render", "office", "--seconds", "1", "--seed", seed, "--out", str(tmp_path)],
            "2**63 - 1",
        )
    usage_error(capsys, ["scene", "generate", "--seed", "1e20", "--out", str(out)], "not an integer: '1e20'")
    assert not out.exists()
    assert main(["scene", "generate", "--seed", str(2**63 - 1), "--out", str(out)]) == 0
    assert "seed: 9223372036854775807" in out.read_text()


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_workers_below_one_are_refused(tmp_path, capsys, workers):
    argv = ["dataset", "generate", "--config", "ci", "--workers", workers, "--out", str(tmp_path / "d")]
    usage_error(capsys, argv, f"argument --workers: must be >= 1, got {workers}")
    assert not (tmp_path / "d").exists()


def test_max_rate_below_the_tracking_rate_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["simulate", "office", "--seconds", "0.1", "--tracking-rate", "240", "--max-rate", "100"]
    assert main([*argv, "--out", str(out)]) == 2
    one_error_line(capsys, "--max-rate 100 is below --tracking-rate 240")
    assert not out.exists()


def test_an_empty_frames_file_is_named_and_leaves_no_output(tmp_path, capsys):
    frames = write_frames_file(tmp_path / "frames.h5", np.zeros(0), gray=np.zeros((0, H, W), np.float32))
    out = tmp_path / "events.h5"
    assert main(["events", str(frames), "--out", str(out)]) == 2
    one_error_line(capsys, f"{frames}: no frames")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames.h5"]


def test_frame_times_that_go_back_are_refused_before_any_output(tmp_path, capsys):
    frames = write_frames_file(tmp_path / "frames.h5", [0.0, 0.001, 0.002, 0.0015])
    assert main(["events", str(frames), "--out", str(tmp_path / "events.h5")]) == 2
    one_error_line(capsys, f"{frames}: frame times must increase, but t[3]=0.0015 s follows t[2]=0.002 s")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames.h5"]


def _killed_frames_partial(tmp_path, monkeypatch):
    """The partial output of an ``etsim render`` killed after its first checkpoint."""
    from etsim.config import dump_yaml
    from etsim.render.frames_file import FramesJob, write_frames
    from etsim.render.stream import FrameStream
    from etsim.scene import build_scene
    from etsim.scene.generate import generate_scene

    spec = generate_scene(2, "room")
    spec = spec.model_copy(update={"camera": spec.camera.model_copy(update={"width": 64, "height": 48})})
    job = FramesJob(dump_yaml(spec), spec.name, seconds=0.02, rate=500.0, seed=0)
    calls = {"n": 0}
    original = FrameStream.render_at

    def dying(self, t):
        calls["n"] += 1
        if calls["n"] == 6:
            raise KeyboardInterrupt
        return original(self, t)

    monkeypatch.setattr(FrameStream, "render_at", dying)
    out = tmp_path / "frames.h5"
    with pytest.raises(KeyboardInterrupt), FrameStream(build_scene(spec)) as stream:
        write_frames(stream, job, out, flush_every=4)
    return partial_path(out)


def test_an_unfinished_frames_partial_is_refused(tmp_path, capsys, monkeypatch):
    partial = _killed_frames_partial(tmp_path, monkeypatch)
    for given in (partial, partial / "000000.h5"):
        assert main(["events", str(given), "--out", str(tmp_path / "events.h5")]) == 2
        one_error_line(capsys, f"{given}: unfinished, the partial output of a killed or running")


def test_an_unfinished_events_partial_is_refused(tmp_path):
    writer = EventFileWriter(tmp_path / "events.h5", width=W, height=H, attrs={}, job="j")
    writer.append(make_events(np.array([1]), np.array([2]), np.array([5]), np.array([True])), 10)
    writer.checkpoint({"k": np.zeros(1)})
    writer.abort()
    partial = partial_path(tmp_path / "events.h5")
    for given in (partial, partial / "000000.h5"):
        with pytest.raises(EtsimError, match=r"\.events\.h5\.partial(/000000\.h5)?: unfinished"):
            EventFile(given)


def test_a_flipped_byte_in_a_frames_attribute_header_names_the_file(tmp_path, capsys):
    frames = write_frames_file(tmp_path / "frames.h5", np.arange(5) / 1000)
    flip_attribute_header(frames, "scene")
    with h5py.File(frames) as f, pytest.raises(RuntimeError, match="Error iterating over attributes"):
        dict(f.attrs)  # what h5py itself says: no file name
    assert main(["events", str(frames), "--out", str(tmp_path / "events.h5")]) == 2
    one_error_line(capsys, f"{frames}: unreadable, damaged or truncated HDF5 data (Error iterating")


def test_a_flipped_byte_in_an_events_attribute_header_names_the_file(tmp_path):
    with EventFileWriter(tmp_path / "events.h5", width=W, height=H, attrs={"scene": "x"}, job="j") as w:
        path = w.close(1000)
    flip_attribute_header(path, "duration_us")
    with pytest.raises(EtsimError, match=rf"^{path}: unreadable, damaged or truncated HDF5 data"):
        EventFile(path)


def test_a_corrupted_compressed_chunk_names_the_file(tmp_path, capsys):
    frames = write_frames_file(tmp_path / "frames.h5", np.arange(5) / 1000)
    with h5py.File(frames) as f:
        chunk = f["gray"].id.get_chunk_info(2)
    assert chunk.filter_mask == 0  # compressed, so Blosc checks its header
    flip_byte(frames, chunk.byte_offset)  # the Blosc version byte
    assert main(["events", str(frames), "--out", str(tmp_path / "events.h5")]) == 2
    one_error_line(capsys, f"{frames}: unreadable, damaged or truncated HDF5 data (Can't synchronously read")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames.h5"]  # no partial without a checkpoint


def test_a_corrupted_events_chunk_names_the_file(tmp_path):
    n = 5000
    events = make_events(np.arange(n) % W, np.zeros(n), np.arange(n), np.ones(n, bool))
    with EventFileWriter(
        tmp_path / "events.h5", width=W, height=H, attrs={}, job="j", chunk_events=1000
    ) as w:
        w.append(events, n)
        path = w.close(n)
    with h5py.File(path) as f:
        chunk = f["events/t"].id.get_chunk_info(2)
    flip_byte(path, chunk.byte_offset)
    with EventFile(path) as f, pytest.raises(EtsimError, match=rf"^{path}: unreadable.*Can't synchronously"):
        f.read_all()


def test_view_of_a_truncated_episode_log_names_it(tmp_path, capsys):
    episode = tmp_path / "klt" / "office_0"
    episode.mkdir(parents=True)
    npz = episode / "episode.npz"
    np.savez_compressed(npz, agent=np.array("klt"), T_wc_gt=np.zeros((100, 4, 4)))
    whole = npz.read_bytes()
    npz.write_bytes(whole[: len(whole) // 2])
    assert main(["view", str(episode)]) == 2
    one_error_line(capsys, f"{npz}: not a readable episode log")
    for offset in range(0, len(whole), 7):  # a flipped byte anywhere
        damaged = bytearray(whole)
        damaged[offset] ^= 0xFF
        npz.write_bytes(bytes(damaged))
        if main(["view", str(episode), "--out", str(tmp_path / "r.rrd")]) != 2:
            capsys.readouterr()  # a byte that no reader checks (zip padding, a name's case) may pass
            continue
        one_error_line(capsys, f"{npz}: not ")


def test_out_onto_a_folder_names_the_folder_not_a_temporary_file(tmp_path, capsys):
    folder = tmp_path / "here"
    folder.mkdir()
    assert main(["scene", "generate", "--seed", "1", "--out", str(folder)]) == 2
    err = one_error_line(capsys, f"--out {folder}: a folder")
    assert ".tmp" not in err
    assert list(folder.iterdir()) == []


def test_an_atomic_write_onto_a_folder_names_the_folder(tmp_path):
    from etsim.files import write_text_atomic

    with pytest.raises(IsADirectoryError) as raised:
        write_text_atomic(tmp_path, "x")
    assert raised.value.filename == str(tmp_path) and list(tmp_path.iterdir()) == []


def test_preview_that_cannot_be_written_fails_before_rendering(tmp_path, capsys, monkeypatch):
    from etsim.render import stream

    def no_render(*args, **kwargs):
        raise AssertionError("rendered before finding that the sheet cannot be written")

    monkeypatch.setattr(stream.FrameStream, "__init__", no_render)
    (tmp_path / "afile").write_text("")
    assert main(["scene", "preview", "tabletop", "--out", str(tmp_path / "afile" / "p.png")]) == 2
    one_error_line(capsys, f"--out {tmp_path / 'afile' / 'p.png'}: {tmp_path / 'afile'} is a file")
    assert main(["scene", "preview", "tabletop", "--times", "5000", "--out", str(tmp_path / "p.png")]) == 2
    one_error_line(capsys, "--times 5000: the contact sheet would be", "over PNG's 1,000,000")
    assert not (tmp_path / "p.png").exists()


def test_checkpoint_errors_never_advise_an_unsafe_load(tmp_path, capsys):
    import torch

    class RunsCode:
        def __reduce__(self):
            return (print, ("ran",))

    code = tmp_path / "code.pt"
    torch.save({"model": RunsCode()}, code)
    plain = tmp_path / "plain.pt"
    plain.write_bytes(pickle.dumps({"x": 1}))
    for path, reason in ((code, "GLOBAL print was not an allowed global"), (plain, "Unsupported operand")):
        argv = [
            "eval",
            "vo",
            "--agents",
            "etramamba",
            "--checkpoint",
            str(path),
            "--out",
            str(tmp_path / "o"),
        ]
        assert main(argv) == 2
        err = one_error_line(capsys, f"{path}: not a readable checkpoint", reason)
        assert "weights_only" not in err and "trust" not in err and "safe_globals" not in err


def test_dataset_check_names_a_missing_sidecar(ci_dataset, tmp_path, capsys):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(ci_dataset, copy)
    scene = json.loads((copy / "manifest.json").read_text())["scenes"]
    first = next(iter(scene.values()))["file"]
    sidecar = (copy / first).with_suffix(".json")
    sidecar.unlink()
    assert main(["dataset", "check", str(copy)]) == 2
    err = capsys.readouterr().err
    assert f"{sidecar}: missing (the sidecar of scene" in err and "Traceback" not in err


def test_duration_rounds_to_the_nearest_microsecond(tmp_path):
    """2.055 s is 2,055,000 µs (ceil(2.055 * 1e6) is 2,055,001), so ms_to_idx has entries for ms 0..2055."""
    assert math.ceil(2.055 * 1e6) == 2_055_001 and to_us(2.055) == 2_055_000
    frames = write_frames_file(tmp_path / "frames.h5", [0.0, 1.0, 2.055])
    (path,) = from_frames.events_from_frames(frames, load_event_config("clean"), 0, tmp_path / "events.h5")
    with EventFile(path) as f:
        assert f.duration_us == 2_055_000
    with h5py.File(path) as f:
        assert f["ms_to_idx"].shape == (2056,)


def test_event_times_count_from_the_first_frame_and_t_offset_holds_its_sim_time(tmp_path):
    """Frames from 1.5 s: ``t + t_offset`` is each event's sim time in µs as the pixel model emits it."""
    times = 1.5 + np.arange(12) / 1000
    frames = write_frames_file(tmp_path / "frames.h5", times)
    config = load_event_config("clean")
    (path,) = from_frames.events_from_frames(frames, config, 7, tmp_path / "events.h5")
    sensor = EventSimulator(H, W, config, seed=camera_seeds(7, 1)[0])
    with h5py.File(frames) as f:
        gray = f["gray"][:]
    expected = np.concatenate([sensor.step(gray[i], float(t)) for i, t in enumerate(times)])
    with EventFile(path) as f:
        events = f.read_all()
        assert f.t_offset_us == 1_500_000 and f.duration_us == 11_000
    assert len(events) > 10 and events.dtype == EVENT_DTYPE
    assert np.array_equal(events["t"] + 1_500_000, expected["t"])
    assert np.array_equal(events[["x", "y", "p"]], expected[["x", "y", "p"]])
    assert events["t"].min() >= 0 and events["t"].max() <= 11_000


def test_a_failed_run_without_a_checkpoint_leaves_no_partial_and_one_with_one_keeps_it(tmp_path, monkeypatch):
    frames = write_frames_file(tmp_path / "frames.h5", np.arange(12) / 1000)
    real_step, calls = EventSimulator.step, []

    def failing(self, gray, t):
        calls.append(t)
        if len(calls) == 6:
            raise KeyboardInterrupt
        return real_step(self, gray, t)

    monkeypatch.setattr(EventSimulator, "step", failing)
    out = tmp_path / "events.h5"
    with pytest.raises(KeyboardInterrupt):
        from_frames.events_from_frames(frames, load_event_config("clean"), 0, out, checkpoint_frames=500)
    assert not partial_path(out).exists() and not out.exists()
    calls.clear()
    with pytest.raises(KeyboardInterrupt):
        from_frames.events_from_frames(frames, load_event_config("clean"), 0, out, checkpoint_frames=4)
    assert partial_path(out).exists()  # resumable from its checkpoint at frame 4
