"""The sim clock: moves the rig and mocap bodies along their trajectories and integrates free bodies."""

from etsim.sim.scene_sim import SceneSim

__all__ = ["SceneSim"]
