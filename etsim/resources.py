"""Where bundled data lives: the checkout's ``scenes/`` and ``configs/``, or their copies in a wheel."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Literal


def data_dir(name: Literal["scenes", "configs"]) -> Path:
    """The folder of bundled ``scenes`` or ``configs`` (a checkout's own folder first, else the wheel's)."""
    checkout = Path(__file__).resolve().parents[1] / name
    if checkout.is_dir():
        return checkout
    installed = importlib.util.find_spec(f"etsim.bundled_{name}")  # a namespace package: data only
    if installed is None or not installed.submodule_search_locations:
        raise FileNotFoundError(f"no bundled {name}: not in {checkout}, no etsim.bundled_{name} installed")
    return Path(next(iter(installed.submodule_search_locations)))
