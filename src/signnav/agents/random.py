"""The random baseline: actions drawn with the expert's action frequencies, as VLN-CE's."""

from __future__ import annotations

from typing import Any

import numpy as np

from signnav.errors import SignnavError

# VLN-CE's random baseline draws actions with the expert's action frequencies on the training split. These are
# the signnav oracle's on lsi train (benchmarks/oracle_action_frequencies.py, every 40th episode: 1.5 % STOP,
# 60.7 % FORWARD, 18.7 % LEFT, 19.1 % RIGHT), rounded.
RANDOM_ACTION_PROBS = (0.015, 0.605, 0.19, 0.19)


class RandomAgent:
    """Random actions, drawn with the expert's action frequencies (``RANDOM_ACTION_PROBS``), as VLN-CE's
    random baseline. Seeded per episode from ``seed`` and the seed ``reset`` is given (the runner derives it
    from its own seed and the episode's id), so results do not depend on the order in which episodes run."""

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

    def reset(self, destination: str, seed: int | None = None) -> None:
        key = [self.seed] if seed is None else [self.seed, int(seed)]
        self.rng = np.random.default_rng(np.random.SeedSequence(key))

    def act(self, observation: dict[str, Any]) -> int:
        return int(self.rng.choice(4, p=self.probs))
