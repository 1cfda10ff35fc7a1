"""Argument types for the commands' numeric options: a bad value is an argparse error (exit 2) naming it."""

from __future__ import annotations

import argparse
import math

#: Largest seed: seeds are stored as int64 (HDF5 attributes, numpy arrays), so a larger one cannot be kept.
MAX_SEED = 2**63 - 1


def seed_int(text: str) -> int:
    """A seed, an integer in ``[0, MAX_SEED]`` (numpy's generators take no negative seed)."""
    value = _parse(text, int)
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, 2**63 - 1], got {value}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 (counts)."""
    value = _parse(text, int)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (rates)."""
    value = _parse(text, float)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _parse(text: str, kind: type) -> int | float:
    try:
        return kind(text)
    except ValueError:
        what = "an integer" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
