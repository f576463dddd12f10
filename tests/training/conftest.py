"""Shared by the training tests: synthetic episode sequences (no rendering) and their simulator config."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from signnav.env.config import sim_config
from signnav.sim.simulator import SimConfig
from signnav.training.data import START_ACTION, EpisodeSequence

SYNTHETIC_SIZE = 8  # frames and hint crops of synthetic sequences are 8 x 8


@pytest.fixture(scope="session")
def synthetic_sim() -> SimConfig:
    return sim_config(width=SYNTHETIC_SIZE, crop_size=SYNTHETIC_SIZE)


@pytest.fixture(scope="session")
def make_sequence() -> Callable[..., EpisodeSequence]:
    """``make_sequence(episode_id, length, seed=...)``: random frames and actions of 8 x 8 frames."""

    def make(
        episode_id: int, length: int, seed: int | None = None, scene_id: str = "scene-0"
    ) -> EpisodeSequence:
        rng = np.random.default_rng(episode_id if seed is None else seed)
        s = SYNTHETIC_SIZE
        actions = rng.integers(0, 4, length).astype(np.uint8)
        sequence = dict(
            episode_id=episode_id,
            scene_id=scene_id,
            rgb=rng.integers(0, 256, (length, s, s, 3), dtype=np.uint8),
            depth=rng.uniform(0, 10, (length, s, s, 1)).astype(np.float16),
            hint=rng.integers(0, 256, (length, s, s, 3), dtype=np.uint8),
            hint_box=rng.uniform(0, 1, (length, 5)).astype(np.float32),
            hint_visible=rng.integers(0, 2, length).astype(np.uint8),
            oracle_actions=rng.integers(0, 4, length).astype(np.uint8),
            actions=actions,
            previous_actions=np.concatenate([[START_ACTION], actions[:-1]]).astype(np.uint8),
        )
        second = rng.integers(0, 4, length).astype(np.uint8)  # drawn last: the arrays above are unchanged
        alternatives = np.where(rng.random(length) < 0.3, second, sequence["oracle_actions"]).astype(np.uint8)
        return EpisodeSequence(**sequence, oracle_alternatives=alternatives)

    return make
