"""The machine a benchmark ran on, recorded beside its numbers; importing it sets up the process as etsim.

Every benchmark imports this module before it runs a kernel, so :func:`etsim.setup_process` here gives
the benchmarks the kernel cap and malloc tuning of the ``etsim`` command; the record says what applied.
"""

from __future__ import annotations

import os
import platform

import mujoco
import numba
import torch

from etsim import setup_process
from etsim.kernel_isa import CAPS

_SETUP = setup_process()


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
        "kernel_caps": {k: os.environ.get(k) for k in CAPS},
        "malloc_tuned": _SETUP["malloc_tuned"],
        "platform": platform.platform(),
    }
