"""Gymnasium environments: closed-loop event-camera visual odometry in MuJoCo scenes.

Registered on ``import etsim`` as ``etsim/EventVO-v0`` (mono+depth) and ``etsim/EventVOStereo-v0``;
``gymnasium.make(id, scene=..., config=...)`` takes a bundled scene name or a scene path and an
:class:`EnvConfig`, a dict, a YAML path or nothing (``configs/env/default.yaml``).
"""

from etsim.envs.actions import ActionError
from etsim.envs.config import EnvConfig, load_env_config
from etsim.envs.event_vo import EventVOEnv

__all__ = ["ActionError", "EnvConfig", "EventVOEnv", "load_env_config"]
