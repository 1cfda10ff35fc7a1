"""Atomic writes: the finished file's mode follows the umask, a failed write leaves nothing behind."""

from __future__ import annotations

import os
import stat

import pytest

from etsim.files import atomic_path, write_text_atomic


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
