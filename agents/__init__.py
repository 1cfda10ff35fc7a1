"""Agents for the etsim EventVO environments: one interface (:class:`agents.base.Agent`) for every policy."""

from agents.base import Agent, features_action, run_episode
from agents.klt import KLTAgent
from agents.oracle import OracleAgent

__all__ = ["Agent", "KLTAgent", "OracleAgent", "features_action", "run_episode"]
