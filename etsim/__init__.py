"""etsim: a simulation-in-the-loop testbed for event-camera 3D feature tracking and visual odometry.

Importing it registers the Gymnasium environments ``etsim/EventVO-v0`` (mono+depth) and
``etsim/EventVOStereo-v0`` (stereo): at once when gymnasium is imported already, else the moment it is
(so ``import etsim`` stays light for the command line, which parses before importing anything heavy);
their module is imported only when one is made. Nothing else changes on import: :func:`setup_process`
(called first by the ``etsim`` command) caps torch's, oneDNN's, MKL's and OpenCV's IPP x86 kernels at
AVX2, so seeded runs give the same numbers on other CPUs, and keeps freed memory in glibc's heap for
reuse; call it before torch or OpenCV run a kernel to get the command's numbers and speed.
"""

import importlib.abc
import importlib.machinery
import importlib.util
import sys
from types import ModuleType

from etsim.process import setup_process

__all__ = ["ENV_IDS", "setup_process"]

__version__ = "0.1.0"

#: The registered environment ids and whether each is the stereo variant.
ENV_IDS = {"etsim/EventVO-v0": False, "etsim/EventVOStereo-v0": True}


def _register_envs(gymnasium: ModuleType) -> None:
    """Register :data:`ENV_IDS` with gymnasium (once: importlib.reload must not warn about overriding)."""
    for env_id, stereo in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point="etsim.envs.event_vo:EventVOEnv", kwargs={"stereo": stereo}
            )


class _RegisterOnImport(importlib.abc.MetaPathFinder):
    """Finds gymnasium through the other finders and registers the envs as soon as it has loaded."""

    def find_spec(
        self, name: str, path: object, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        """Gymnasium's own spec, its loader wrapped to register the envs after it runs; None for others."""
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_and_register(module: ModuleType) -> None:
            exec_module(module)
            _register_envs(module)

        spec.loader.exec_module = exec_and_register  # type: ignore[method-assign]
        return spec


if "gymnasium" in sys.modules:
    _register_envs(sys.modules["gymnasium"])
elif not any(isinstance(finder, _RegisterOnImport) for finder in sys.meta_path):
    sys.meta_path.insert(0, _RegisterOnImport())
