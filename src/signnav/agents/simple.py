"""The reference agents: the oracle (the expert, privileged) and random."""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from signnav.agents.base import register_agent
from signnav.episodes.format import Episode
from signnav.errors import SignnavError

# VLN-CE's random baseline draws actions with the expert's action frequencies on the training split. These are
# the signnav oracle's on lsi train (benchmarks/oracle_action_frequencies.py, every 40th episode: 1.5 % STOP,
# 60.7 % FORWARD, 18.7 % LEFT, 19.1 % RIGHT), rounded.
RANDOM_ACTION_PROBS = (0.015, 0.605, 0.19, 0.19)


@register_agent("oracle")
class OracleAgent:
    """The expert: takes ``info["oracle_action"]`` (the geodesic expert of :mod:`signnav.sim.oracle`)."""

    privileged = True

    def reset(self, episode: Episode) -> None:
        self.episode = episode

    def act(self, observation: dict[str, Any]) -> int:
        info = observation.get("info")
        if info is None or "oracle_action" not in info:
            raise SignnavError(
                "the oracle agent needs the simulator's info (observation['info']['oracle_action'])"
            )
        return int(info["oracle_action"])


@register_agent("random")
class RandomAgent:
    """Random actions, drawn with the expert's action frequencies (``RANDOM_ACTION_PROBS``), as VLN-CE's
    random baseline. Seeded per episode from ``seed`` and the episode's id, so results do not depend on the order in
    which episodes run."""

    privileged = False

    def __init__(self, seed: int = 0, probs: tuple[float, ...] = RANDOM_ACTION_PROBS) -> None:
        probs = np.asarray(probs, dtype=np.float64)
        if probs.shape != (4,) or (probs < 0).any() or not np.isclose(probs.sum(), 1.0):
            raise SignnavError(
                f"random agent: probs must be 4 non-negative numbers summing to 1, got {probs.tolist()}"
            )
        self.seed = int(seed)
        self.probs = probs
        self.rng = np.random.default_rng(self.seed)

    def reset(self, episode: Episode) -> None:
        key = zlib.crc32(f"{episode.scene_id}/{episode.episode_id}".encode())
        self.rng = np.random.default_rng(np.random.SeedSequence([self.seed, key]))

    def act(self, observation: dict[str, Any]) -> int:
        return int(self.rng.choice(4, p=self.probs))
