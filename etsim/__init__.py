"""etsim: a simulation-in-the-loop testbed for event-camera 3D feature tracking and visual odometry."""

__version__ = "0.1.0"
