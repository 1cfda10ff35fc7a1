"""Atomic writes: the finished file's mode follows the umask, a failed write leaves nothing behind."""

from __future__ import annotations

import os
import stat

import pytest

from etsim.files import atomic_path, remove_temp_files, write_text_atomic


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_finished_file_has_the_mode_open_would_give(tmp_path):
    path = write_text_atomic(tmp_path / "results.json", "{}")
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~_umask()  # 0644 under 0022, never mkstemp's 0600
    with open(tmp_path / "plain.txt", "w") as f:
        f.write("x")
    assert path.stat().st_mode == (tmp_path / "plain.txt").stat().st_mode
    assert path.read_text() == "{}"


def test_a_failed_write_leaves_the_old_file_and_no_debris(tmp_path):
    path = write_text_atomic(tmp_path / "table.md", "old")
    with pytest.raises(RuntimeError), atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["table.md"]


def test_remove_temp_files_takes_what_atomic_path_makes_and_nothing_else(tmp_path):
    keep = [tmp_path / "scene.h5", tmp_path / ".hidden", tmp_path / "notes.tmp"]
    for p in keep:
        p.write_text("x")
    # writes their process never finished, as after kill -9: entered, never left
    writes = [atomic_path(tmp_path / "scene.h5", suffix=".h5"), atomic_path(tmp_path / "m.json")]
    a, b = (w.__enter__() for w in writes)
    a.write_text("half")
    assert remove_temp_files(tmp_path) == sorted([a, b])
    assert sorted(tmp_path.iterdir()) == sorted(keep) and (tmp_path / "scene.h5").read_text() == "x"
