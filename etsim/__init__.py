"""etsim: a simulation-in-the-loop testbed for event-camera 3D feature tracking and visual odometry.

Importing it registers the Gymnasium environments ``etsim/EventVO-v0`` (mono+depth) and
``etsim/EventVOStereo-v0`` (stereo); their module is imported only when one is made. It also caps
torch's, oneDNN's, MKL's and OpenCV's IPP x86 kernels at AVX2, so seeded runs give the same numbers on
other CPUs (:mod:`etsim.kernel_isa`; ``ETSIM_NATIVE_KERNELS=1`` skips it), and keeps freed memory in
glibc's heap for reuse (:mod:`etsim.allocator`; ``ETSIM_MALLOC_TUNING=0`` skips it).
"""

from etsim.kernel_isa import cap_kernel_isa

cap_kernel_isa()  # before anything runs a torch or OpenCV kernel

import gymnasium  # noqa: E402

from etsim.allocator import tune_malloc  # noqa: E402

tune_malloc()

__version__ = "0.1.0"

#: The registered environment ids and whether each is the stereo variant.
ENV_IDS = {"etsim/EventVO-v0": False, "etsim/EventVOStereo-v0": True}

for _env_id, _stereo in ENV_IDS.items():
    if _env_id not in gymnasium.registry:  # importlib.reload must not warn about overriding
        gymnasium.register(
            id=_env_id, entry_point="etsim.envs.event_vo:EventVOEnv", kwargs={"stereo": _stereo}
        )
