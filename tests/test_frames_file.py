"""``frames.h5``: layout, same seed same bytes, and a killed render resumes to the same file."""

from __future__ import annotations

import h5py
import hdf5plugin  # noqa: F401
import numpy as np
import pytest

from etsim.config import dump_yaml
from etsim.render.frames_file import FramesJob, write_frames
from etsim.render.stream import FrameStream
from etsim.scene import build_scene
from etsim.scene.generate import generate_scene


def _small(kind: str, seed: int = 2, mode: str = "mono"):
    spec = generate_scene(seed, kind)
    return spec.model_copy(
        update={"camera": spec.camera.model_copy(update={"width": 64, "height": 48, "mode": mode})}
    )


def _job(spec, seconds=0.02, rate=500.0) -> FramesJob:
    return FramesJob(
        scene_yaml=dump_yaml(spec), scene_name=spec.name, seconds=seconds, rate=rate, seed=spec.seed
    )


def _render(spec, path, job=None):
    with FrameStream(build_scene(spec)) as stream:
        return write_frames(stream, job or _job(spec), path, flush_every=4)


def test_layout_and_attributes(tmp_path):
    spec = _small("tabletop", mode="stereo")
    path = _render(spec, tmp_path / "frames.h5")
    with h5py.File(path) as f:
        assert f["gray"].shape == (11, 48, 64) and f["gray"].dtype == np.float32
        assert f["depth"].shape == (11, 48, 64) and f["depth"].dtype == np.float32
        np.testing.assert_allclose(f["t"][:], np.arange(11) / 500.0)
        assert f["T_wc"].shape == (11, 4, 4) and f["K"].shape == (3, 3)
        assert f["right/gray"].shape == (11, 48, 64) and f["right/T_wc"].shape == (11, 4, 4)
        assert f.attrs["baseline"] == pytest.approx(spec.camera.baseline_m)
        assert (f.attrs["width"], f.attrs["height"], f.attrs["rate"]) == (64, 48, 500.0)
        assert f.attrs["scene"] == spec.name and "resume_state" not in f.attrs
        gray = f["gray"][:]
        assert 0.0 <= gray.min() and gray.max() <= 1.0
    assert not list(tmp_path.glob(".*partial"))


def test_same_seed_identical_bytes(tmp_path):
    a = _render(_small("room"), tmp_path / "a" / "frames.h5")
    b = _render(_small("room"), tmp_path / "b" / "frames.h5")
    assert a.read_bytes() == b.read_bytes()
    c = _render(_small("room", seed=3), tmp_path / "c" / "frames.h5")
    with h5py.File(a) as fa, h5py.File(c) as fc:
        assert not np.array_equal(fa["gray"][:], fc["gray"][:])


def test_killed_render_resumes_to_the_same_data(tmp_path, monkeypatch):
    """With free bodies in the scene the physics state, not only the clock, must survive the kill."""
    spec = _small("objects")
    job = _job(spec, seconds=0.05, rate=200.0)
    whole = _render(spec, tmp_path / "whole" / "frames.h5", job)
    out = tmp_path / "killed" / "frames.h5"
    calls = {"n": 0}
    original = FrameStream.render_at

    def dying(self, t):
        calls["n"] += 1
        if calls["n"] == 7:
            raise KeyboardInterrupt
        return original(self, t)

    monkeypatch.setattr(FrameStream, "render_at", dying)
    with pytest.raises(KeyboardInterrupt):
        _render(spec, out, job)
    assert not out.exists() and (out.parent / ".frames.h5.partial").exists()
    monkeypatch.setattr(FrameStream, "render_at", original)
    _render(spec, out, job)
    with h5py.File(whole) as fw, h5py.File(out) as fr:
        for name in ("gray", "depth", "t", "T_wc"):
            np.testing.assert_array_equal(fw[name][:], fr[name][:])
