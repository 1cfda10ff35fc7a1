"""x86 CPU kernels capped at AVX2 in this process, so a seeded run gives the same numbers on other CPUs.

Torch's vectorised ATen kernels, oneDNN (the convolutions) and MKL (the matrix products) each pick a code
path for the CPU they run on, and the paths round differently. The closed loop is chaotic, so a last-bit
change in the tracker's output makes another episode: with ATen and oneDNN capped at AVX2, an AVX-512 CPU
gives the E-TraMamba episodes of an AVX2-only one, at 1 thread or 2; KLT and the oracle use neither. The
cap costs 2-10 % of the shipped mono tracker's speed on an AVX-512 CPU (docs/experiments.md,
reproducibility). MKL's path also depends on the vendor: ``MKL_ENABLE_INSTRUCTIONS`` caps it on Intel
CPUs, but whether an Intel CPU then rounds as an AMD one does is not measured. OpenCV's IPP (its
``matchTemplate``, the stereo agents' row match) picks its own path too, and ``OPENCV_IPP=avx2`` makes
the stereo episodes of an AVX-512 CPU those of an AVX2 one.

:func:`etsim.setup_process` applies the cap (each variable only when it is not set already);
``ETSIM_NATIVE_KERNELS=1`` leaves the libraries their own choice. Each library reads its variable at its
first kernel, so neither torch nor OpenCV may have run one before: :func:`cap_kernel_isa` warns when
either has chosen past AVX2.
"""

from __future__ import annotations

import os
import platform
import sys
import warnings

#: Environment variable that, set to 1, leaves every library its own choice of CPU kernels.
ENV = "ETSIM_NATIVE_KERNELS"
#: What each library reads, and the value that caps it at AVX2.
CAPS = {
    "ATEN_CPU_CAPABILITY": "avx2",
    "ONEDNN_MAX_CPU_ISA": "AVX2",
    "MKL_ENABLE_INSTRUCTIONS": "AVX2",
    "OPENCV_IPP": "avx2",
}


def cap_kernel_isa() -> dict[str, str]:
    """Set each variable of :data:`CAPS` that is not set yet; the ones set. None off x86-64 or opted out."""
    if os.environ.get(ENV, "0") == "1" or platform.machine().lower() not in ("x86_64", "amd64"):
        return {}
    added = {name: value for name, value in CAPS.items() if name not in os.environ}
    os.environ.update(added)
    torch = sys.modules.get("torch")
    if "ATEN_CPU_CAPABILITY" in added and torch is not None:
        native = torch.backends.cpu.get_cpu_capability()  # torch's choice, fixed at its first kernel
        if native not in ("AVX2", "DEFAULT"):
            warnings.warn(
                f"torch ran CPU kernels before `etsim.setup_process()` and chose {native}, not AVX2: "
                f"seeded E-TraMamba runs may differ from other machines' (call it first, or set {ENV}=1 "
                "to silence this)",
                RuntimeWarning,
                stacklevel=3,
            )
    cv2 = sys.modules.get("cv2")
    if "OPENCV_IPP" in added and cv2 is not None and "AVX-512" in cv2.ipp.getIppVersion():
        warnings.warn(
            f"cv2 ran IPP kernels before `etsim.setup_process()` and chose AVX-512: seeded stereo runs "
            f"may differ from other machines' (call it first, or set {ENV}=1 to silence this)",
            RuntimeWarning,
            stacklevel=3,
        )
    return added
