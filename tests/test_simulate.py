"""``etsim simulate`` and ``etsim events``: files, adaptive render times, determinism, killed runs."""

from __future__ import annotations

import h5py
import hdf5plugin  # noqa: F401
import numpy as np
import pytest
from conftest import ROOM_OBJECTS, keyframe_scene

from etsim.cli.main import main
from etsim.config import dump_yaml
from etsim.events import from_frames
from etsim.events.config import load_event_config
from etsim.events.events_file import EventFile
from etsim.events.pixel_model import EventSimulator
from etsim.events.simulate import SimulateJob, simulate
from etsim.render.flow import max_image_speed
from etsim.render.stream import FrameStream
from etsim.scene import build_scene
from etsim.scene.generate import generate_scene


def small(kind: str, seed: int = 2, mode: str = "mono", width: int = 64, height: int = 48):
    spec = generate_scene(seed, kind)
    camera = spec.camera.model_copy(update={"width": width, "height": height, "mode": mode})
    return spec.model_copy(update={"camera": camera})


def job_for(spec, seconds=0.05, **kw) -> SimulateJob:
    return SimulateJob(
        scene_yaml=dump_yaml(spec),
        scene_name=spec.name,
        seconds=seconds,
        config=load_event_config(kw.pop("config", "default")),
        seed=kw.pop("seed", 0),
        **kw,
    )


def read_events(path):
    with EventFile(path) as f:
        return f.read_all()


def test_outputs_layout_stereo(tmp_path):
    spec = small("room", mode="stereo")
    report = simulate(build_scene(spec), job_for(spec), tmp_path)
    names = sorted(p.name for p in report.paths)
    assert names == ["events.h5", "events_right.h5", "tracking.h5"]
    left, right = read_events(tmp_path / "events.h5"), read_events(tmp_path / "events_right.h5")
    assert len(left) > 100 and len(right) > 100 and not np.array_equal(left, right)
    assert left["t"].max() <= 50_000 and np.all(np.diff(left["t"]) >= 0)
    with h5py.File(tmp_path / "tracking.h5") as f:
        np.testing.assert_allclose(f["t"][:], np.arange(13) / 240.0)
        assert f["depth"].shape == (13, 48, 64) and f["right/depth"].shape == (13, 48, 64)
        assert f["T_wc"].shape == (13, 4, 4) and "gray" not in f
    with EventFile(tmp_path / "events.h5") as f:
        assert (
            f.attrs["camera"] == "left"
            and load_event_config("default").model_dump_json() == f.attrs["config"]
        )
    assert not list(tmp_path.glob(".*partial"))


def test_seconds_between_two_tracking_steps_end_at_the_last_step(tmp_path):
    """0.0123 s at 240 Hz: the steps cover [0, 0.0123] and end at 3 / 240 = 0.0125 s, and so do the files."""
    spec = small("room")
    simulate(build_scene(spec), job_for(spec, seconds=0.0123), tmp_path)
    with h5py.File(tmp_path / "tracking.h5") as f:
        np.testing.assert_allclose(f["t"][:], np.arange(4) / 240.0)
    with EventFile(tmp_path / "events.h5") as f:
        assert f.duration_us == 12_500 and f.read_all()["t"].max() <= 12_500


def test_renders_every_tracking_step_and_bounds_the_motion_between_renders(tmp_path, monkeypatch):
    spec = small("room")
    times = []
    original = FrameStream.render_at

    def spy(self, t):
        frame = original(self, t)
        times.append((t, max_image_speed(frame, self.sim)))
        return frame

    monkeypatch.setattr(FrameStream, "render_at", spy)
    simulate(build_scene(spec), job_for(spec, seconds=0.1, bound_px=0.1), tmp_path)
    t = np.array([a for a, _ in times])
    speed = np.array([s for _, s in times])
    steps = np.arange(25) / 240.0
    assert np.isin(steps, t).all()  # every tracking step is rendered exactly
    # between two renders, the fastest pixel moves at most the bound (the speed changes little within one)
    assert np.all(np.diff(t) > 0)
    assert np.max(speed[:-1] * np.diff(t)) <= 0.1 + 1e-9
    assert len(t) > 2 * len(steps)  # this scene moves fast enough to need renders between steps


def test_adaptive_rate_keeps_the_events_that_the_tracking_rate_loses(tmp_path):
    """A fast pan (~15 px per tracking step). Against renders 5x denser than needed, adaptive rendering
    gives the same events per pixel; frames at the tracking rate alone blend the texture passing a
    pixel between frames and lose events (the main complaint about frame-based simulators)."""
    pan = [((0, -1, 1.2), (-1.5, 1.5, 0.6)), ((0, -1, 1.2), (1.5, 1.5, 0.6))]
    spec = keyframe_scene(pan, [dict(o) for o in ROOM_OBJECTS], width=96, height=72)
    spec = spec.model_copy(update={"trajectory": spec.trajectory.model_copy(update={"times": [0.0, 0.05]})})
    scene = build_scene(spec)

    def per_pixel(name, **kw):
        simulate(scene, job_for(spec, seconds=0.05, config="clean", **kw), tmp_path / name)
        e = read_events(tmp_path / name / "events.h5")
        return np.bincount(e["y"].astype(int) * 96 + e["x"], minlength=96 * 72).astype(float)

    dense = per_pixel("dense", bound_px=0.1)
    adaptive = per_pixel("adaptive", bound_px=0.5)
    coarse = per_pixel("coarse", min_rate_hz=240.0, max_rate_hz=240.0)

    def distance(a):
        return np.abs(a - dense).sum() / dense.sum()

    assert distance(adaptive) < 0.1
    assert distance(coarse) > 0.3


def test_same_seed_identical_files_and_seed_matters(tmp_path):
    spec = small("tabletop")
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        simulate(build_scene(spec), job_for(spec, seed=seed, config="noisy"), tmp_path / name)
    a, b, c = (read_events(tmp_path / n / "events.h5") for n in "abc")
    assert a.tobytes() == b.tobytes() and a.tobytes() != c.tobytes()


@pytest.mark.parametrize("kill_share", [0.15, 0.8])  # before the first checkpoint, after a few
def test_killed_simulate_is_absent_then_resumes_to_identical_files(tmp_path, monkeypatch, kill_share):
    spec = small("objects")  # free bodies: the physics state must survive the kill too
    job = job_for(spec, seconds=0.06, config="noisy")
    whole = simulate(build_scene(spec), job, tmp_path / "whole", checkpoint_steps=4)
    kill_at = round(kill_share * whole.renders)
    calls = {"n": 0}
    original = FrameStream.render_at

    def dying(self, t):
        calls["n"] += 1
        if calls["n"] == kill_at:
            raise KeyboardInterrupt
        return original(self, t)

    monkeypatch.setattr(FrameStream, "render_at", dying)
    out = tmp_path / "killed"
    with pytest.raises(KeyboardInterrupt):
        simulate(build_scene(spec), job, out, checkpoint_steps=4)
    assert not (out / "events.h5").exists() and not (out / "tracking.h5").exists()
    monkeypatch.setattr(FrameStream, "render_at", original)
    resumed = simulate(build_scene(spec), job, out, checkpoint_steps=4)
    if kill_share > 0.5:  # it went on from a checkpoint rather than starting over
        assert resumed.renders < whole.renders - 4
        assert 0 < resumed.resumed_s < job.seconds  # what the summary's rates leave out
        assert resumed.renders_before > 0
    else:
        assert resumed.resumed_s == whole.resumed_s == 0
    assert read_events(out / "events.h5").tobytes() == read_events(whole.paths[0]).tobytes()
    assert (resumed.total_renders, resumed.total_events) == (whole.renders, whole.events)
    with h5py.File(out / "tracking.h5") as fa, h5py.File(whole.paths[-1]) as fb:
        for name in ("t", "T_wc", "depth"):
            np.testing.assert_array_equal(fa[name][:], fb[name][:])


def _events_killed_at_frame_20(monkeypatch, frames, cfg, out) -> None:
    """``events_from_frames`` (checkpoints every 8 frames) killed at the pixel model's 20th step."""
    calls = {"n": 0}
    original = EventSimulator.step

    def dying(self, gray, t):
        calls["n"] += 1
        if calls["n"] == 20:
            raise KeyboardInterrupt
        return original(self, gray, t)

    monkeypatch.setattr(EventSimulator, "step", dying)
    with pytest.raises(KeyboardInterrupt):
        from_frames.events_from_frames(frames, cfg, 0, out, checkpoint_frames=8)
    monkeypatch.setattr(EventSimulator, "step", original)


def test_events_command_from_frames_and_resume(tmp_path, capsys, monkeypatch):
    spec_path = tmp_path / "scene.yaml"
    spec_path.write_text(dump_yaml(small("room", mode="stereo")))
    assert (
        main(["render", str(spec_path), "--seconds", "0.03", "--rate", "1000", "--out", str(tmp_path)]) == 0
    )
    out = tmp_path / "ev" / "events.h5"
    assert main(["events", str(tmp_path / "frames.h5"), "--config", "noisy", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}" in printed and "events_right.h5" in printed
    whole = read_events(out)
    assert len(whole) > 100 and len(read_events(tmp_path / "ev" / "events_right.h5")) > 100

    again = tmp_path / "again" / "events.h5"
    cfg = load_event_config("noisy")
    _events_killed_at_frame_20(monkeypatch, tmp_path / "frames.h5", cfg, again)
    assert not again.exists()
    from_frames.events_from_frames(tmp_path / "frames.h5", cfg, 0, again, checkpoint_frames=8)
    assert read_events(again).tobytes() == whole.tobytes()


def test_events_of_re_rendered_frames_do_not_resume_the_old_partial(tmp_path, monkeypatch):
    """A run killed on one frames.h5, then the frames rendered anew (another seed) at the same path: the
    rerun starts afresh and equals a fresh run on the new frames, not a mix of both."""
    spec_path = tmp_path / "scene.yaml"
    spec_path.write_text(dump_yaml(small("room")))
    render = ["render", str(spec_path), "--seconds", "0.03", "--rate", "1000", "--out", str(tmp_path)]
    assert main(render) == 0
    cfg, out = load_event_config("default"), tmp_path / "ev" / "events.h5"
    _events_killed_at_frame_20(monkeypatch, tmp_path / "frames.h5", cfg, out)
    assert main([*render, "--seed", "5"]) == 0
    from_frames.events_from_frames(tmp_path / "frames.h5", cfg, 0, out, checkpoint_frames=8)
    fresh = tmp_path / "fresh" / "events.h5"
    from_frames.events_from_frames(tmp_path / "frames.h5", cfg, 0, fresh, checkpoint_frames=8)
    assert read_events(out).tobytes() == read_events(fresh).tobytes()


def test_bad_input_to_the_commands(tmp_path, capsys):
    assert main(["events", str(tmp_path / "none.h5"), "--out", str(tmp_path / "e.h5")]) == 2
    assert "none.h5: no such frames file" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("cutoff_hz: fast\n")
    assert (
        main(["simulate", "tabletop", "--seconds", "0.01", "--config", str(bad), "--out", str(tmp_path)]) == 2
    )
    assert "bad.yaml: cutoff_hz: " in capsys.readouterr().err
    spec_path = tmp_path / "scene.yaml"
    spec_path.write_text(dump_yaml(small("room")))
    assert (
        main(["render", str(spec_path), "--seconds", "0.005", "--rate", "1000", "--out", str(tmp_path)]) == 0
    )
    frames = str(tmp_path / "frames.h5")
    assert main(["events", frames, "--out", frames]) == 2
    assert "the frames file itself" in capsys.readouterr().err
    assert main(["events", frames, "--out", str(tmp_path)]) == 2
    assert f"{tmp_path}: a folder" in capsys.readouterr().err
    (tmp_path / "afile").write_text("")
    assert main(["simulate", "tabletop", "--seconds", "0.01", "--out", str(tmp_path / "afile" / "run")]) == 2
    assert "afile" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exited:  # argparse: usage and the error, status 2
        main(["render", "office", "--seconds", "0.01", "--seed", "-1", "--out", str(tmp_path)])
    expected = "argument --seed: must be an integer in [0, 2**63 - 1], got -1"
    assert exited.value.code == 2 and expected in capsys.readouterr().err
    out = tmp_path / "zero_bound"
    with pytest.raises(SystemExit) as exited:  # refused before any output is opened
        main(["simulate", "office", "--seconds", "0.01", "--bound-px", "0", "--out", str(out)])
    assert exited.value.code == 2 and "argument --bound-px: must be a finite number > 0, got 0" in (
        capsys.readouterr().err
    )
    assert not out.exists()
