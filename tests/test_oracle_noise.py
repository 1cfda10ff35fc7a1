"""The oracle's noise models against independent truth: a flat wall at a known depth, pinhole reprojection.

Every point lies on a fronto-parallel wall at ``Z`` metres, so a pixel moved by the noise and lifted through
the depth map must stay on the wall, and its reprojection gives back the noise the model promised.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from agents import OracleAgent, OracleNoise, make_agent
from etsim.errors import EtsimError
from etsim.eval.trackers import Sensor
from etsim.geometry import backproject, project

W, H, Z, DT = 346, 260, 2.0, 1 / 240
K = np.array([[225.0, 0.0, W / 2], [0.0, 225.0, H / 2], [0.0, 0.0, 1.0]])
N = 2000  # points, so a standard deviation comes out within a few percent


def _truth(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(ids (N,), camera-frame points (N, 3)) on the wall, their pixels well inside the image."""
    uv = np.random.default_rng(seed).uniform([40, 40], [W - 40, H - 40], (N, 2))
    return np.arange(N, dtype=np.int64) + 100, backproject(K, uv, np.full(N, Z))


def _act(agent: OracleAgent, k: int, ids, points, depth: bool = True) -> dict[str, np.ndarray]:
    """The agent's action at step ``k`` (time ``k * DT``) for the true features ``points``."""
    oracle = {"ids": ids, "points": points.astype(np.float32), "valid": np.ones(len(ids), np.int8)}
    obs = {"depth": np.full((H, W), Z, np.float32)} if depth else {}
    return agent.act(obs, {"oracle": oracle, "t": k * DT})


def _pixel_errors(action: dict[str, np.ndarray], points: np.ndarray) -> np.ndarray:
    """(N, 2) pixel error of every sent point against its true pixel."""
    assert action["valid"].all()
    return project(K, action["points"].astype(np.float64))[0] - project(K, points)[0]


def _started(noise: OracleNoise, depth: bool = True) -> OracleAgent:
    agent = OracleAgent(noise=noise, seed=3)
    obs = {"depth": np.full((H, W), Z, np.float32)} if depth else {}
    agent.reset(obs, {}, Sensor(K, W, H))
    return agent


@pytest.mark.parametrize("depth", [True, False], ids=["depth map", "stereo: true depth"])
def test_pixel_noise_has_its_spread_and_keeps_the_point_on_the_surface(depth):
    ids, points = _truth()
    agent = _started(OracleNoise(pixels=0.5), depth)
    first, second = (_act(agent, k, ids, points, depth) for k in range(2))
    for action in (first, second):
        np.testing.assert_allclose(action["points"][:, 2], Z, rtol=1e-6)  # lifted onto the wall
        error = _pixel_errors(action, points)
        np.testing.assert_allclose(error.std(axis=0), 0.5, rtol=0.06)
        assert np.abs(error.mean(axis=0)).max() < 0.05
    change = _pixel_errors(second, points) - _pixel_errors(first, points)
    assert abs(np.corrcoef(change[:, 0], _pixel_errors(first, points)[:, 0])[0, 1] + 0.707) < 0.05  # redrawn


def test_a_pixel_walk_starts_at_the_first_sight_and_spreads_with_the_square_root_of_time():
    ids, points = _truth()
    agent = _started(OracleNoise(walk_px=1.0, walk_s=0.1))  # 1 px per axis after 0.1 s = 24 steps
    spread = {}
    for k in range(97):
        error = _pixel_errors(_act(agent, k, ids, points), points)
        if k in (0, 24, 96):
            spread[k] = error.std(axis=0)
    np.testing.assert_allclose(spread[0], 0.0, atol=1e-4)  # exact where first seen
    np.testing.assert_allclose(spread[24], 1.0, rtol=0.06)
    np.testing.assert_allclose(spread[96], 2.0, rtol=0.06)  # four times as long: twice the spread
    late = np.arange(N, 2 * N, dtype=np.int64) + 100  # new ids at step 97 start exact again
    np.testing.assert_allclose(_pixel_errors(_act(agent, 97, late, points), points), 0.0, atol=1e-3)


def test_a_pixel_moved_off_the_depth_map_is_dropped_and_noise_repeats_with_the_seed():
    ids = np.array([7, 8], np.int64)
    points = backproject(K, np.array([[0.2, H / 2], [W / 2, H / 2]]), np.full(2, Z))  # one at the edge
    runs = []
    for _ in range(2):
        agent = _started(OracleNoise(pixels=2.0))
        runs.append([_act(agent, k, ids, points) for k in range(40)])
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a["points"], b["points"])
    edge = np.array([action["valid"][0] for action in runs[0]])
    assert 0 < edge.sum() < len(edge)  # off the image about half the time, then not sent
    assert all(action["valid"][1] for action in runs[0])
    assert all(not action["points"][0].any() for action in runs[0] if not action["valid"][0])


def test_noise_specs_parse_and_bad_ones_name_the_problem():
    assert OracleNoise.parse("0.005") == OracleNoise(metres=0.005)
    assert OracleNoise.parse("1e-3") == OracleNoise(metres=0.001)
    assert OracleNoise.parse("0.5px") == OracleNoise(pixels=0.5)
    assert OracleNoise.parse("1.1px@0.2s") == OracleNoise(walk_px=1.1, walk_s=0.2)
    assert make_agent("oracle:0.5px", 64).noise == OracleNoise(pixels=0.5)
    assert make_agent("oracle", 64).noise == OracleNoise()
    for bad in ("abc", "-1", "0.5pxx", "1px@0s", "1px@", "1@0.2s", "nan", "1-2px"):
        with pytest.raises(EtsimError, match=re.escape(f"oracle noise '{bad}': need a non-negative number")):
            OracleNoise.parse(bad)
    with pytest.raises(EtsimError, match=re.escape("OracleNoise.walk_s must be > 0")):
        OracleNoise(walk_px=1.0, walk_s=0.0)
    with pytest.raises(EtsimError, match="metres do not combine with pixel noise"):
        OracleNoise(metres=0.01, walk_px=1.0)
