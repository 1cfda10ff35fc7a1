"""glibc malloc tuning by ``etsim.setup_process()``: on glibc, skipped by the opt-out, never on import."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from etsim import allocator


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_tune_malloc_applies_on_glibc(monkeypatch):
    monkeypatch.delenv(allocator.ENV, raising=False)
    assert allocator.tune_malloc()


def test_tune_malloc_opt_out(monkeypatch):
    monkeypatch.setenv(allocator.ENV, "0")
    assert not allocator.tune_malloc()


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_import_alone_leaves_malloc_as_it_is():
    """libc is loaded (to call mallopt) by setup_process, never by the import."""
    code = (
        "import ctypes\n"
        "loads, real = [], ctypes.CDLL\n"
        "ctypes.CDLL = lambda *a, **k: loads.append(a) or real(*a, **k)\n"
        "import etsim\n"
        "assert loads == [], loads\n"
        "assert etsim.setup_process()['malloc_tuned'] and loads == [(None,)], loads\n"
    )
    env = {k: v for k, v in os.environ.items() if k != allocator.ENV}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
