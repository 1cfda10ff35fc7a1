"""The process settings that etsim's commands start with: reproducible CPU kernels and a reusing allocator.

``import etsim`` changes nothing process-wide beyond registering its environments; the ``etsim`` command
(and the benchmarks, the tests and the evaluation workers) call :func:`setup_process` first. A library
user who wants the same numbers as the command on another x86 CPU, and its speed, calls it too, before
torch or OpenCV run a kernel.
"""

from __future__ import annotations

from etsim.allocator import tune_malloc
from etsim.kernel_isa import cap_kernel_isa


def setup_process() -> dict:
    """Cap x86 kernels at AVX2 and tune glibc's malloc for this process; what was applied.

    The cap (:mod:`etsim.kernel_isa`) makes seeded runs repeat across CPUs; ``ETSIM_NATIVE_KERNELS=1``
    skips it. The malloc tuning (:mod:`etsim.allocator`) keeps freed tensors' memory for reuse;
    ``ETSIM_MALLOC_TUNING=0`` skips it. Calling it again changes nothing more.
    """
    return {"kernel_caps": cap_kernel_isa(), "malloc_tuned": tune_malloc()}
