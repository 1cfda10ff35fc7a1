"""The machine a benchmark ran on, recorded beside its numbers."""

from __future__ import annotations

import os
import platform

import mujoco
import numba
import torch


def machine() -> dict:
    cpu = next(
        (ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "?"
    )
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "torch": torch.__version__,
        "numba": numba.__version__,
        "numba_threads": numba.get_num_threads(),
        "MUJOCO_GL": os.environ.get("MUJOCO_GL"),
        "platform": platform.platform(),
    }
