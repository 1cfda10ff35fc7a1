"""Where the bundled scenes and configs live: the checkout's top-level folders, or the installed copies."""

from __future__ import annotations

import importlib.resources
from pathlib import Path
from typing import Literal


def data_dir(name: Literal["scenes", "configs"]) -> Path:
    """The folder of bundled ``scenes`` or ``configs`` (a checkout's own folder first)."""
    checkout = Path(__file__).resolve().parents[1] / name
    if checkout.is_dir():
        return checkout
    return Path(str(importlib.resources.files(f"etsim.bundled_{name}")))
