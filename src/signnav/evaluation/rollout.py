"""Running an agent through one episode of an environment, keeping what the metrics and pictures need."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from signnav.agents.base import Agent
from signnav.env.signnav_env import SignNavEnv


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
        distance_to_goal: geodesic distance (m) where it ended.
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
    distance_to_goal: float
    min_distance_to_goal: float
    collisions: int
    extra: dict[str, Any] = field(default_factory=dict)


def run_episode(
    env: SignNavEnv,
    agent: Agent,
    episode_id: int,
    on_step: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    seed: int = 0,
) -> Rollout:
    """Run ``agent`` through episode ``episode_id`` of ``env``; ``on_step(observation, info)`` sees every step
    (the start included)."""
    observation, info = env.reset(seed=seed, options={"episode_id": int(episode_id)})
    episode = env.episode
    assert episode is not None
    agent.reset(episode)
    positions = [np.asarray(info["position"], dtype=np.float64)]
    actions: list[int] = []
    collisions = 0
    least = float(info["distance_to_goal"])
    if on_step is not None:
        on_step(observation, info)
    while True:
        seen = dict(observation, info=info) if getattr(agent, "privileged", False) else observation
        action = int(agent.act(seen))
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
        distance_to_goal=float(info["distance_to_goal"]),
        min_distance_to_goal=least,
        collisions=collisions,
    )
