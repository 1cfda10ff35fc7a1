"""glibc malloc tuning on import: applied on glibc, skipped by the opt-out."""

from __future__ import annotations

import platform

import pytest

from etsim import allocator


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_tune_malloc_applies_on_glibc(monkeypatch):
    monkeypatch.delenv(allocator.ENV, raising=False)
    assert allocator.tune_malloc()


def test_tune_malloc_opt_out(monkeypatch):
    monkeypatch.setenv(allocator.ENV, "0")
    assert not allocator.tune_malloc()
