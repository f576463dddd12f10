"""Agents: one protocol, ``reset(episode)`` / ``act(observation) -> action``, and one registry of them by name.

    from signnav.agents import make_agent
    agent = make_agent("oracle")

An agent sees the environment's observation (``rgb``, ``depth``, ``hint``, ``hint_box``, ``hint_visible``) and
the destination's name (``episode.goal.place``, given at reset). Only a *privileged* agent (the oracle) is
also handed the simulator's ``info`` (as ``observation["info"]``), which holds the expert's action.
"""

from signnav.agents.base import AGENTS, Agent, make_agent, register_agent
from signnav.agents.rule import RuleAgent
from signnav.agents.simple import OracleAgent, RandomAgent

__all__ = ["AGENTS", "Agent", "OracleAgent", "RandomAgent", "RuleAgent", "make_agent", "register_agent"]
