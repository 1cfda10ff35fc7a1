"""etsim: a simulation-in-the-loop testbed for event-camera 3D feature tracking and visual odometry."""

import os

# MuJoCo picks its GL backend when it is first imported; headless EGL (Mesa on a CPU) unless the user chose.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
