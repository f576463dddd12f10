"""The agent protocol and the registry that finds agents by name."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from signnav.episodes.format import Episode
from signnav.errors import SignnavError


@runtime_checkable
class Agent(Protocol):
    """What every agent does. ``privileged`` agents are also given the simulator's ``info``."""

    privileged: bool

    def reset(self, episode: Episode) -> None:
        """Start ``episode`` (an agent may read its destination's name, ``episode.goal.place``)."""

    def act(self, observation: dict[str, Any]) -> int:
        """The action (0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT) for this observation."""


AGENTS: dict[str, Callable[..., Agent]] = {}


def register_agent(name: str) -> Callable[[Callable[..., Agent]], Callable[..., Agent]]:
    """Class decorator: make an agent available to ``make_agent(name)`` and ``signnav eval --agent name``."""

    def add(factory: Callable[..., Agent]) -> Callable[..., Agent]:
        if name in AGENTS and AGENTS[name] is not factory:
            raise ValueError(f"an agent called {name!r} is registered already")
        AGENTS[name] = factory
        return factory

    return add


def make_agent(name: str, **kwargs: Any) -> Agent:
    """The agent registered as ``name``; SignnavError listing the agents otherwise."""
    _load_builtin()
    if name not in AGENTS:
        raise SignnavError(f"unknown agent {name!r}; agents are {', '.join(sorted(AGENTS))}")
    return AGENTS[name](**kwargs)


def _load_builtin() -> None:
    import signnav.agents.rule  # noqa: F401  (registers rule)
    import signnav.agents.simple  # noqa: F401  (registers oracle and random)
