"""glibc malloc settings for this process: freed blocks of up to 32 MiB stay in the heap for reuse.

Torch's CPU tensors come from malloc. With glibc's defaults a block above the (dynamic) mmap threshold
is mapped on allocation and unmapped on free, and heap memory above the trim threshold goes back to
the OS, so a loop that allocates the same MB-sized tensors every call faults their pages in again each
time. Measured in a small_mono window forward (20 points, 1 thread, 2-core VM): 46 -> 40 ms, the
``exp(delta A)`` of one scan 490 -> 110 us. The settings cost memory only as freed space kept (at most
``TRIM_THRESHOLD`` at the heap's top). :func:`etsim.setup_process` applies them on glibc;
``ETSIM_MALLOC_TUNING=0`` leaves malloc as it is.
"""

from __future__ import annotations

import ctypes
import os
import platform

#: Environment variable that, set to 0, makes :func:`tune_malloc` leave malloc as it is.
ENV = "ETSIM_MALLOC_TUNING"
#: Blocks up to this size come from the heap (glibc's largest dynamic mmap threshold on 64-bit).
MMAP_THRESHOLD = 32 * 2**20
#: Free memory at the heap's top kept before it is returned to the OS.
TRIM_THRESHOLD = 128 * 2**20
# mallopt parameters (glibc malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def tune_malloc() -> bool:
    """Set glibc's mmap and trim thresholds (module docstring); False where not glibc or opted out."""
    if os.environ.get(ENV, "1") == "0" or platform.libc_ver()[0] != "glibc":
        return False
    libc = ctypes.CDLL(None)
    ok = libc.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
    return libc.mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1 and ok
