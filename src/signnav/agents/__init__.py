"""Agents: one protocol (:class:`signnav.observation.Agent`: ``reset(destination)`` / ``act(observation)``)
and one registry of them by name, imported lazily so that torch loads only when a learned agent is chosen.

    from signnav.agents import make_agent
    agent = make_agent("rule")

An agent sees the environment's observation (``rgb``, ``depth``, ``hint``, ``hint_box``, ``hint_visible``) and
is told the destination's name at reset: what a robot in the building would have. The oracle alone is
*privileged*: :func:`signnav.runs.rollout.run_episode` gives it the episode and the simulator's ``info``
through a separate, explicit path (``reset_episode`` / ``act_with_info``).
"""

from __future__ import annotations

import importlib
from typing import Any

from signnav.errors import SignnavError

# name -> "module:Class". A new agent is one line here; nothing is imported until it is made.
AGENTS: dict[str, str] = {
    "oracle": "signnav.agents.oracle:OracleAgent",
    "random": "signnav.agents.random:RandomAgent",
    "rule": "signnav.agents.rule:RuleAgent",
    "start": "signnav.agents.start:StartAgent",
}


def agent_class(name: str) -> type:
    """The class registered as ``name``; SignnavError listing the agents otherwise."""
    if name not in AGENTS:
        raise SignnavError(f"unknown agent {name!r}; agents are {', '.join(sorted(AGENTS))}")
    module, _, attribute = AGENTS[name].partition(":")
    return getattr(importlib.import_module(module), attribute)


def make_agent(name: str, **kwargs: Any) -> Any:
    """A new agent ``name`` made with ``kwargs`` (e.g. ``checkpoint=`` for a learned one); SignnavError for
    an unknown name or an option the agent does not take."""
    cls = agent_class(name)
    try:
        return cls(**kwargs)
    except TypeError as error:
        raise SignnavError(f"agent {name!r}: {error}") from None


__all__ = ["AGENTS", "agent_class", "make_agent"]
