"""Agents for the etsim EventVO environments: one interface (:class:`agents.base.Agent`) for every policy."""

from __future__ import annotations

from pathlib import Path

from agents.base import Agent, features_action, run_episode
from agents.etramamba import ETraMambaAgent, default_checkpoint
from agents.klt import KLTAgent
from agents.oracle import OracleAgent
from etsim.errors import EtsimError

#: The agents ``etsim eval vo --agents`` knows, by name.
AGENT_NAMES = ("etramamba", "klt", "oracle")


def make_agent(name: str, max_features: int, checkpoint: str | Path | None = None) -> Agent:
    """The agent ``name`` for an env with ``max_features`` slots; ``checkpoint`` for E-TraMamba."""
    if name == "etramamba":
        return ETraMambaAgent(checkpoint, max_features=max_features)
    if name == "klt":
        return KLTAgent(max_features)
    if name == "oracle":
        return OracleAgent()
    raise EtsimError(f"agent {name!r}: not one of {', '.join(AGENT_NAMES)}")


__all__ = [
    "AGENT_NAMES",
    "Agent",
    "ETraMambaAgent",
    "KLTAgent",
    "OracleAgent",
    "default_checkpoint",
    "features_action",
    "make_agent",
    "run_episode",
]
