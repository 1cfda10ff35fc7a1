"""Small hand-built scenes with known geometry, shared by the rendering tests."""

from __future__ import annotations

import os

# Tests that use mujoco.Renderer directly need a headless backend before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from etsim import setup_process
from etsim.geometry import matrix_to_quat_wxyz
from etsim.scene.spec import SceneSpec

setup_process()  # the tests run as the etsim command does: capped kernels, tuned malloc

#: A stereo model config small enough to train in seconds (the training and recipe tests).
TINY_MODEL = {
    "mode": "stereo",
    "d_model": 16,
    "d_state": 4,
    "groups": 1,
    "cnn_channels": [8],
    "cnn_strides": [2],
    "cnn_pool": 2,
    "corr_hidden": 16,
    "pos_hidden": 16,
    "fusion_hidden": 32,
    "head_hidden": 16,
    "affine_hidden": 8,
    "patch_size": 15,
}


def look_at(position, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """OpenCV camera rotation (columns: x right, y down, z forward in world) looking at ``target``."""
    z = np.asarray(target, float) - np.asarray(position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def keyframe_scene(
    poses: list[tuple[tuple, tuple]],
    objects: list[dict],
    *,
    width=160,
    height=120,
    mode="mono",
    baseline=0.1,
    fovy=60.0,
    msaa=0,
    seed=3,
) -> SceneSpec:
    """A scene whose rig visits ``(position, target)`` poses at t = 0, 1, 2, ... s (one pose: it stays)."""
    poses = poses if len(poses) > 1 else poses * 2
    quats = [tuple(matrix_to_quat_wxyz(look_at(p, t))) for p, t in poses]
    tex = {"t": {"kind": "pink", "seed": seed, "size": 256, "contrast": 0.9}}
    return SceneSpec.model_validate(
        {
            "name": "test",
            "camera": {
                "mode": mode,
                "width": width,
                "height": height,
                "fovy_deg": fovy,
                "baseline_m": baseline,
                "msaa_samples": msaa,
            },
            "trajectory": {
                "kind": "keyframes",
                "times": [float(i) for i in range(len(poses))],
                "positions": [p for p, _ in poses],
                "quats_wxyz": quats,
            },
            "textures": tex,
            "materials": {"m": {"texture": "t", "texture_size_m": 0.5}},
            "objects": objects,
        }
    )


ROOM_OBJECTS = [
    {"name": "floor", "shape": "box", "size": (8, 8, 0.1), "pos": (0, 0, -0.05), "material": "m"},
    {"name": "wall", "shape": "box", "size": (8, 0.1, 3), "pos": (0, 3, 1.5), "material": "m"},
    {
        "name": "slab",
        "shape": "box",
        "size": (0.8, 0.5, 0.6),
        "pos": (0.3, 1.2, 0.3),
        "euler_deg": (0, 0, 35),
        "material": "m",
    },
    {
        "name": "rock",
        "shape": "hull",
        "size": (0.4, 0.4, 0.3),
        "pos": (-0.6, 1.0, 0.15),
        "material": "m",
        "seed": 4,
    },
]


@pytest.fixture
def room_objects() -> list[dict]:
    return [dict(o) for o in ROOM_OBJECTS]


@pytest.fixture(scope="session")
def ci_dataset(tmp_path_factory):
    """The ``ci`` dataset config generated once per pytest run (two small stereo scenes)."""
    from etsim.data.config import load_dataset_config
    from etsim.data.generate import generate_dataset

    out = tmp_path_factory.mktemp("ci_dataset")
    generate_dataset(load_dataset_config("ci"), out, progress=False)
    return out


@pytest.fixture(scope="module")
def one_torch_thread():
    """One torch thread for a test module: the pixel model and the tracker at test sizes are fastest on one,
    and two threads thrash on a busy 2-core machine."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
