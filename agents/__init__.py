"""Agents for the etsim EventVO environments: one interface (:class:`agents.base.Agent`) for every policy."""

from __future__ import annotations

import math
from pathlib import Path

from agents.base import Agent, features_action, run_episode
from agents.etramamba import ETraMambaAgent, check_drives, default_checkpoint
from agents.klt import KLTAgent
from agents.oracle import OracleAgent
from etsim.errors import EtsimError

#: The agents ``etsim eval vo --agents`` knows, by name; ``oracle:NOISE_M`` is the oracle with Gaussian
#: noise of that many metres on each coordinate of its features (:class:`OracleAgent`).
AGENT_NAMES = ("etramamba", "klt", "oracle")


def make_agent(name: str, max_features: int, checkpoint: str | Path | None = None) -> Agent:
    """The agent ``name`` for an env with ``max_features`` slots; ``checkpoint`` for E-TraMamba."""
    kind, noise = parse_agent(name)
    if kind == "etramamba":
        return ETraMambaAgent(checkpoint, max_features=max_features)
    if kind == "klt":
        return KLTAgent(max_features)
    return OracleAgent(noise_m=noise)


def parse_agent(name: str) -> tuple[str, float]:
    """(kind, oracle noise in metres) of an agent name of :data:`AGENT_NAMES`, or ``oracle:NOISE_M``."""
    kind, sep, arg = name.partition(":")
    if kind not in AGENT_NAMES:
        raise EtsimError(f"agent {name!r}: not one of {', '.join(AGENT_NAMES)} (or oracle:NOISE_M)")
    if not sep:
        return kind, 0.0
    if kind != "oracle":
        raise EtsimError(f"agent {name!r}: only the oracle takes a parameter (oracle:NOISE_M)")
    try:
        noise = float(arg)
    except ValueError:
        raise EtsimError(
            f"agent {name!r}: the oracle's noise must be a number of metres, not {arg!r}"
        ) from None
    if not (math.isfinite(noise) and noise >= 0):
        raise EtsimError(f"agent {name!r}: the oracle's noise must be a non-negative number of metres")
    return kind, noise


__all__ = [
    "AGENT_NAMES",
    "Agent",
    "ETraMambaAgent",
    "KLTAgent",
    "OracleAgent",
    "check_drives",
    "default_checkpoint",
    "features_action",
    "make_agent",
    "parse_agent",
    "run_episode",
]
