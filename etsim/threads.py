"""CPU threads for torch and numba together: numba's OpenMP layer resets the count both of them use.

When numba's OpenMP threading layer starts (the first parallel region that runs on its pool; in the
EventVO env, the pixel model's at the first step) it sets the process's OpenMP thread count to numba's
own, and torch's intra-op pool reads that count: a ``torch.set_num_threads(1)`` (or
``OMP_NUM_THREADS=1``) made before then lasts only until then. Setting numba's count too keeps both.
"""

from __future__ import annotations

import numba
import torch

from etsim.errors import EtsimError


def set_cpu_threads(n: int) -> int:
    """Run torch and numba's parallel kernels on ``n`` threads; the count set, the same for both.

    At most numba's pool (``NUMBA_NUM_THREADS``, one per core by default): numba's layer would bring
    torch's count down to it anyway when it starts.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise EtsimError(f"threads must be a positive integer, got {n!r}")
    count = min(n, numba.config.NUMBA_NUM_THREADS)
    numba.set_num_threads(count)
    torch.set_num_threads(count)
    return count
