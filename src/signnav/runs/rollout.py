"""Running an agent through one episode of an environment, keeping what the metrics and pictures need.

A non-privileged agent is told the destination's name and sees observations, nothing else. A privileged
agent (the oracle) is given the episode and the simulator's ``info`` at each step, by its own methods
(``reset_episode`` / ``act_with_info``), so that the two paths cannot be mixed up.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from signnav.env.signnav_env import SignNavEnv
from signnav.episodes.format import Episode
from signnav.observation import Agent


@runtime_checkable
class PrivilegedAgent(Protocol):
    """An agent given what the simulator knows: the episode, and ``info`` (the expert's action) each step."""

    privileged: bool

    def reset_episode(self, episode: Episode, seed: int | None = None) -> None: ...

    def act_with_info(self, observation: dict[str, Any], info: dict[str, Any]) -> int: ...


def is_privileged(agent: Any) -> bool:
    """Whether ``agent`` is privileged (declares ``privileged = True``)."""
    return getattr(agent, "privileged", False) is True


def episode_seed(seed: int, episode: Episode) -> int:
    """The seed of one episode's randomness (the env's noise, the agent's draws): from the run's seed and the
    episode's scene and id, so that a result does not depend on which worker ran it, or when."""
    key = zlib.crc32(f"{episode.scene_id}/{episode.episode_id}".encode())
    return int(np.random.SeedSequence([int(seed), key]).generate_state(1, np.uint32)[0])


@dataclass
class Rollout:
    """One episode as the agent ran it.

    Attributes:
        episode_id, scene_id: which episode.
        positions: (N, 3) the agent's position after each step, the start first (turns repeat a position).
        actions: the actions taken.
        stopped: the agent called STOP.
        success: STOP within the goal radius.
        end: why it ended: "stop" or "max_steps".
        max_steps: the episode's step limit.
        distance_to_goal: geodesic distance (m) where it ended (inf when the agent ended where the goal
            cannot be reached from).
        min_distance_to_goal: the least geodesic distance on the way (m).
        collisions: steps that touched a wall.
    """

    episode_id: int
    scene_id: str
    positions: np.ndarray
    actions: list[int]
    stopped: bool
    success: bool
    end: str
    max_steps: int
    distance_to_goal: float
    min_distance_to_goal: float
    collisions: int
    extra: dict[str, Any] = field(default_factory=dict)


def run_episode(
    env: SignNavEnv,
    agent: Agent | PrivilegedAgent,
    episode_id: int,
    on_step: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    seed: int = 0,
) -> Rollout:
    """Run ``agent`` through episode ``episode_id`` of ``env``; ``on_step(observation, info)`` sees every step
    (the start included). ``seed`` and the episode give the episode's seed (:func:`episode_seed`)."""
    episode = env.episode_list[env.index_of(episode_id)]
    this_seed = episode_seed(seed, episode)
    observation, info = env.reset(seed=this_seed, options={"episode_id": int(episode_id)})
    privileged = is_privileged(agent)
    if privileged:
        agent.reset_episode(episode, seed=this_seed)  # type: ignore[union-attr]
    else:
        agent.reset(episode.goal.place, seed=this_seed)  # type: ignore[union-attr]
    positions = [np.asarray(info["position"], dtype=np.float64)]
    actions: list[int] = []
    collisions = 0
    least = float(info["distance_to_goal"])
    if on_step is not None:
        on_step(observation, info)
    while True:
        action = int(
            agent.act_with_info(observation, info)  # type: ignore[union-attr]
            if privileged
            else agent.act(observation)  # type: ignore[union-attr]
        )
        observation, _, terminated, truncated, info = env.step(action)
        actions.append(action)
        positions.append(np.asarray(info["position"], dtype=np.float64))
        collisions += int(info["collided"])
        least = min(least, float(info["distance_to_goal"]))
        if on_step is not None:
            on_step(observation, info)
        if terminated or truncated:
            break
    return Rollout(
        episode_id=int(episode.episode_id),
        scene_id=episode.scene_id,
        positions=np.array(positions),
        actions=actions,
        stopped=bool(terminated),
        success=bool(info.get("success", False)),
        end="stop" if terminated else "max_steps",
        max_steps=int(info["max_steps"]),
        distance_to_goal=float(info["distance_to_goal"]),
        min_distance_to_goal=least,
        collisions=collisions,
    )
