"""The oracle: the expert of :mod:`signnav.sim.oracle`, the one privileged agent."""

from __future__ import annotations

from typing import Any

from signnav.episodes.format import Episode
from signnav.errors import SignnavError


class OracleAgent:
    """The expert: takes ``info["oracle_action"]`` (the geodesic expert of :mod:`signnav.sim.oracle`).

    Privileged: it is given the episode and the simulator's ``info`` through the explicit path of
    :func:`signnav.runs.rollout.run_episode` (``reset_episode`` / ``act_with_info``), never through the
    observation."""

    privileged = True

    def __init__(self) -> None:
        self.episode: Episode | None = None

    def reset_episode(self, episode: Episode, seed: int | None = None) -> None:
        self.episode = episode

    def act_with_info(self, observation: dict[str, Any], info: dict[str, Any]) -> int:
        if "oracle_action" not in info:
            raise SignnavError("the oracle agent needs the simulator's info['oracle_action']")
        return int(info["oracle_action"])
