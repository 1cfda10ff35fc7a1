"""TUM trajectory files: lossless round trip, readable by evo, bad rows named by file and line."""

from __future__ import annotations

import numpy as np
import pytest
from evo.tools import file_interface
from scipy.spatial.transform import Rotation

from etsim.errors import EtsimError
from etsim.vo.tum import read_tum, write_tum


def _trajectory(n: int = 50, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    T[:, :3, 3] = rng.normal(0, 3, (n, 3))
    return 1000.0 + np.arange(n) / 240.0, T


def test_round_trip(tmp_path):
    t, T = _trajectory()
    path = write_tum(tmp_path / "sub" / "est.tum", t, T)
    t2, T2 = read_tum(path)
    assert np.array_equal(t2, t)
    np.testing.assert_allclose(T2, T, rtol=0, atol=1e-14)
    assert not list(path.parent.glob(".*tmp"))  # the atomic write left no temporary file
    first = path.read_text().splitlines()[1].split()
    assert float(first[7]) >= 0  # qw >= 0


def test_evo_reads_our_file(tmp_path):
    t, T = _trajectory()
    traj = file_interface.read_tum_trajectory_file(str(write_tum(tmp_path / "gt.tum", t, T)))
    assert np.array_equal(traj.timestamps, t)
    np.testing.assert_allclose(np.array(traj.poses_se3), T, rtol=0, atol=1e-14)


@pytest.mark.parametrize(
    ("row", "match"),
    [
        ("2.0 0 0 0 0 0 0", "expected 8 numbers"),
        ("2.0 0 0 zero 0 0 0 1", "not a number"),
        ("2.0 0 0 nan 0 0 0 1", "NaN or inf"),
        ("2.0 0 0 0 0 0 0 0.5", "norm 0.5"),
        ("0.5 0 0 0 0 0 0 1", "not after the previous row"),
    ],
)
def test_bad_row_names_file_and_line(tmp_path, row, match):
    path = tmp_path / "bad.tum"
    path.write_text(f"# t tx ty tz qx qy qz qw\n1.0 0 0 0 0 0 0 1\n\n{row}\n")
    with pytest.raises(EtsimError, match=rf"bad\.tum:4: .*{match}"):
        read_tum(path)


def test_empty_or_missing_file(tmp_path):
    (tmp_path / "empty.tum").write_text("# only a comment\n")
    with pytest.raises(EtsimError, match="no poses"):
        read_tum(tmp_path / "empty.tum")
    with pytest.raises(EtsimError, match="cannot read"):
        read_tum(tmp_path / "missing.tum")


def test_write_rejects_bad_input(tmp_path):
    t, T = _trajectory()
    with pytest.raises(EtsimError, match="not strictly increasing"):
        write_tum(tmp_path / "a.tum", t[::-1], T)
    T[2, :3, :3] *= 1.5
    with pytest.raises(EtsimError, match=r"a\.tum: T_wc: rotation part is not a proper rotation in poses 2"):
        write_tum(tmp_path / "a.tum", t, T)
    assert not (tmp_path / "a.tum").exists()
