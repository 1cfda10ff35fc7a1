"""The ``etsim`` command end to end, as a user runs it: generate, render, preview, bad input."""

from __future__ import annotations

import os
import subprocess
import sys

import cv2
import h5py
import hdf5plugin  # noqa: F401
import numpy as np
import yaml

from etsim.cli.main import main

MJCF = """<mujoco>
  <worldbody>
    <geom type="plane" size="3 3 0.1" rgba="0.6 0.5 0.4 1"/>
    <body pos="0 0 0.3"><geom type="box" size="0.2 0.3 0.3" rgba="0.2 0.6 0.3 1"/></body>
  </worldbody>
</mujoco>
"""


def test_generate_render_preview(tmp_path, capsys):
    spec_path = tmp_path / "scene.yaml"
    assert main(["scene", "generate", "--seed", "5", "--kind", "objects", "--out", str(spec_path)]) == 0
    data = yaml.safe_load(spec_path.read_text())
    data["camera"].update(width=80, height=60)
    spec_path.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    assert (
        main(
            [
                "render",
                str(spec_path),
                "--seconds",
                "0.01",
                "--rate",
                "400",
                "--segmentation",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert f"wrote {out / 'frames.h5'}" in capsys.readouterr().out
    with h5py.File(out / "frames.h5") as f:
        assert f["gray"].shape == (5, 60, 80)
        assert f["body_id"].shape == (5, 60, 80) and (f["body_id"][:] >= 0).any()
    png = tmp_path / "sheet.png"
    assert main(["scene", "preview", str(spec_path), "--times", "2", "--out", str(png)]) == 0
    assert cv2.imread(str(png)).shape == (2 * 60, 3 * 80, 3)
    capsys.readouterr()
    assert main(["scene", "preview", str(spec_path), "--out", str(tmp_path / "sheet.jpg")]) == 2
    assert "the contact sheet is a PNG" in capsys.readouterr().err
    (tmp_path / "afile").write_text("")
    assert main(["scene", "generate", "--seed", "1", "--out", str(tmp_path / "afile" / "g.yaml")]) == 2
    assert f"{tmp_path / 'afile'} is a file, not a folder" in capsys.readouterr().err


def test_user_mjcf_gets_a_rig_and_lights(tmp_path):
    xml = tmp_path / "robot.xml"
    xml.write_text(MJCF)
    out = tmp_path / "run"
    assert main(["render", str(xml), "--seconds", "0.004", "--rate", "500", "--out", str(out)]) == 0
    with h5py.File(out / "frames.h5") as f:
        depth = f["depth"][0]
        assert f["gray"][0].std() > 0.01
        assert np.isfinite(depth).all() and depth.min() < 10


def test_a_user_mjcf_keeps_its_physics_and_is_framed_without_its_floor(tmp_path):
    """The file's own gravity and timestep are the scene's; a 50 m floor does not push the orbit out to
    75 m (MuJoCo's extent counts the plane): the rig circles the box at the closest radius, 1.2 m."""
    from etsim.scene import build_scene
    from etsim.scene.library import scene_from_mjcf

    xml = tmp_path / "floating.xml"
    xml.write_text(
        '<mujoco><option gravity="0 0 0" timestep="0.005"/><worldbody>'
        '<geom type="plane" size="50 50 0.1"/><body pos="0 0 0.5"><freejoint/>'
        '<geom type="sphere" size="0.1"/></body></worldbody></mujoco>'
    )
    spec = scene_from_mjcf(xml)
    assert spec.physics.timestep == 0.005 and spec.physics.gravity == (0.0, 0.0, 0.0)
    model = build_scene(spec).model
    assert model.opt.timestep == 0.005 and np.array_equal(model.opt.gravity, [0.0, 0.0, 0.0])
    first = np.array(spec.trajectory.positions[0])
    np.testing.assert_allclose(first[:2], [1.2, 0.0], atol=1e-9)  # centre (0, 0) + radius 1.2 along x
    empty = tmp_path / "empty.xml"
    empty.write_text("<mujoco><worldbody/></mujoco>")
    assert main(["render", str(empty), "--seconds", "0.01", "--out", str(tmp_path / "e")]) == 2


def test_bad_input_exits_2_with_a_named_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ntrajectory: {kind: lookat, positions: [[0,0,1]], targets: [[1,0,1]]}\n")
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "etsim.cli.main",
            "render",
            str(bad),
            "--seconds",
            "1",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2
    assert "bad.yaml: trajectory.lookat.positions" in run.stderr and "Traceback" not in run.stderr
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "etsim.cli.main",
            "render",
            "office",
            "--seconds",
            "-1",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2 and "argument --seconds: must be a finite number > 0, got -1" in run.stderr


def test_renders_headless_when_mujoco_was_imported_first():
    """``import mujoco`` before etsim, with no MUJOCO_GL, must still render through EGL, not GLFW."""
    code = (
        "import mujoco, etsim\n"
        "from etsim.render import FrameStream\n"
        "from etsim.scene import build_scene\n"
        "from etsim.scene.library import resolve_scene\n"
        "with FrameStream(build_scene(resolve_scene('tabletop'))) as s:\n"
        "    print(s.render_at(0.0).left.gray.std() > 0)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "True"
