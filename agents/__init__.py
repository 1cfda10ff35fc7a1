"""Agents for the etsim EventVO environments: one interface (:class:`agents.base.Agent`) for every policy."""

from __future__ import annotations

from pathlib import Path

from agents.base import Agent, features_action, run_episode
from agents.etramamba import ETraMambaAgent, check_drives, default_checkpoint
from agents.klt import KLTAgent
from agents.oracle import OracleAgent, OracleNoise
from etsim.errors import EtsimError

#: The agents ``etsim eval vo --agents`` knows, by name; ``oracle:NOISE`` is the oracle with noise on its
#: features: metres per coordinate (``oracle:0.005``), pixels per step (``oracle:0.5px``) or a pixel random
#: walk (``oracle:1px@0.2s``), :class:`OracleNoise`.
AGENT_NAMES = ("etramamba", "klt", "oracle")


def make_agent(
    name: str, max_features: int, checkpoint: str | Path | None = None, device: str = "cpu"
) -> Agent:
    """The agent ``name`` for ``max_features`` env slots; E-TraMamba's ``checkpoint`` and torch ``device``."""
    kind, noise = parse_agent(name)
    if kind == "etramamba":
        return ETraMambaAgent(checkpoint, max_features=max_features, device=device)
    if kind == "klt":
        return KLTAgent(max_features)
    return OracleAgent(noise=noise)


def parse_agent(name: str) -> tuple[str, OracleNoise]:
    """(kind, oracle noise) of a name of :data:`AGENT_NAMES` or ``oracle:NOISE``; no noise by default."""
    kind, sep, arg = name.partition(":")
    if kind not in AGENT_NAMES:
        raise EtsimError(f"agent {name!r}: not one of {', '.join(AGENT_NAMES)} (or oracle:NOISE)")
    if not sep:
        return kind, OracleNoise()
    if kind != "oracle":
        raise EtsimError(f"agent {name!r}: only the oracle takes a parameter (oracle:NOISE)")
    try:
        return kind, OracleNoise.parse(arg)
    except EtsimError as error:
        raise EtsimError(f"agent {name!r}: {error}") from None


__all__ = [
    "AGENT_NAMES",
    "Agent",
    "ETraMambaAgent",
    "KLTAgent",
    "OracleAgent",
    "OracleNoise",
    "check_drives",
    "default_checkpoint",
    "features_action",
    "make_agent",
    "parse_agent",
    "run_episode",
]
