"""The reference agents: the oracle (the expert, privileged) and random."""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from signnav.agents.base import register_agent
from signnav.episodes.format import Episode
from signnav.errors import SignnavError

# How often VLN-CE's random baseline takes each action (STOP, FORWARD, LEFT, RIGHT): its actions are drawn
# with the frequencies of the expert's actions on the training split, which we measured as about these.
RANDOM_ACTION_PROBS = (0.02, 0.68, 0.15, 0.15)


@register_agent("oracle")
class OracleAgent:
    """The expert: takes ``info["oracle_action"]`` (the geodesic expert of :mod:`signnav.sim.oracle`)."""

    privileged = True

    def reset(self, episode: Episode) -> None:
        self.episode = episode

    def act(self, observation: dict[str, Any]) -> int:
        info = observation.get("info")
        if info is None or "oracle_action" not in info:
            raise SignnavError("the oracle agent needs the simulator's info (observation['info']['oracle_action'])")
        return int(info["oracle_action"])


@register_agent("random")
class RandomAgent:
    """Random actions, STOP rare and MOVE_FORWARD most common (``RANDOM_ACTION_PROBS``), as VLN-CE's random
    baseline. Seeded per episode from ``seed`` and the episode's id, so results do not depend on the order in
    which episodes run."""

    privileged = False

    def __init__(self, seed: int = 0, probs: tuple[float, ...] = RANDOM_ACTION_PROBS) -> None:
        probs = np.asarray(probs, dtype=np.float64)
        if probs.shape != (4,) or (probs < 0).any() or not np.isclose(probs.sum(), 1.0):
            raise SignnavError(f"random agent: probs must be 4 non-negative numbers summing to 1, got {probs.tolist()}")
        self.seed = int(seed)
        self.probs = probs
        self.rng = np.random.default_rng(self.seed)

    def reset(self, episode: Episode) -> None:
        key = zlib.crc32(f"{episode.scene_id}/{episode.episode_id}".encode())
        self.rng = np.random.default_rng(np.random.SeedSequence([self.seed, key]))

    def act(self, observation: dict[str, Any]) -> int:
        return int(self.rng.choice(4, p=self.probs))
