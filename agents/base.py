"""The interface every EventVO agent implements (oracle, KLT baseline, E-TraMamba), and an episode loop.

An agent sees what the env returns and answers with a features action (:mod:`etsim.envs.actions`)::

    obs, info = env.reset(seed=seed)
    agent.reset(obs, info, env.unwrapped.sensor)
    while True:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
        ...

The first :meth:`Agent.act` after :meth:`Agent.reset` answers the reset observation (the features at
``t_0``); each later one answers the observation of the step just taken. ``info["t"]`` is the time of
the observation in seconds.
"""

from __future__ import annotations

import abc
from typing import Any

import gymnasium as gym
import numpy as np

from etsim.errors import EtsimError
from etsim.eval.trackers import Sensor


class Agent(abc.ABC):
    """A policy for ``etsim/EventVO-v0`` and ``etsim/EventVOStereo-v0`` in features mode."""

    name: str

    @abc.abstractmethod
    def reset(self, obs: dict[str, np.ndarray], info: dict[str, Any], sensor: Sensor) -> None:
        """Start an episode from the reset observation, its info and the camera (stereo: ``baseline`` set)."""

    @abc.abstractmethod
    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> dict[str, np.ndarray]:
        """The features action for observation ``obs`` (``ids``, ``points``, ``valid``)."""


def features_action(
    ids: np.ndarray, xyz_cam: np.ndarray, valid: np.ndarray, max_features: int
) -> dict[str, np.ndarray]:
    """N <= ``max_features`` features as a fixed-size action; the slots after them are invalid.

    Slots whose point is not finite are marked invalid and zeroed, so an agent never sends NaN.
    """
    ids, xyz = np.asarray(ids, dtype=np.int64), np.asarray(xyz_cam, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool) & np.isfinite(xyz).all(axis=1)
    n = len(ids)
    if n > max_features or xyz.shape != (n, 3) or valid.shape != (n,):
        raise EtsimError(
            f"features_action: need ids (N,), xyz_cam (N, 3), valid (N,) with N <= {max_features}, "
            f"got {ids.shape}, {xyz.shape}, {valid.shape}"
        )
    action = {
        "ids": np.zeros(max_features, np.int64),
        "points": np.zeros((max_features, 3), np.float32),
        "valid": np.zeros(max_features, np.int8),
    }
    action["ids"][:n] = ids
    action["points"][:n] = np.where(valid[:, None], xyz, 0.0)
    action["valid"][:n] = valid
    return action


def run_episode(
    env: gym.Env, agent: Agent, *, seed: int | None = None, max_steps: int | None = None
) -> list[dict[str, Any]]:
    """Play one episode of ``agent`` in ``env`` (until it ends or ``max_steps``); return every ``info``.

    The first info is the reset's; each later one carries the step's reward as ``info["reward"]``.
    """
    obs, info = env.reset(seed=seed)
    agent.reset(obs, info, env.unwrapped.sensor)
    infos = [info]
    while max_steps is None or len(infos) <= max_steps:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
        infos.append({**info, "reward": reward})
        if terminated or truncated:
            break
    return infos
