"""Inflection weighting (Wijmans et al. 2019, "Embodied Question Answering in Photorealistic Environments
with Point Cloud Perception"; VLN-CE's ``inflection_weight_coef``).

Most of an expert's steps repeat the step before (forward, forward, forward down a hallway), so a model that
copies its previous action scores well on plain cross-entropy. Inflection weighting gives the steps where the
expert's action changes, the inflections, the weight ``coefficient`` and the others 1; the first step of an
episode counts as an inflection. VLN-CE sets the coefficient to 1 / (the fraction of steps that are
inflections) over the training data: 3.2 on R2R.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


def inflections(oracle_actions: np.ndarray) -> np.ndarray:
    """(T,) bool: True where the oracle's action differs from its action at the step before, and at step 0."""
    actions = np.asarray(oracle_actions).reshape(-1)
    changed = np.ones(len(actions), dtype=bool)
    changed[1:] = actions[1:] != actions[:-1]
    return changed


def inflection_weights(oracle_actions: np.ndarray, coefficient: float) -> np.ndarray:
    """(T,) float32 weights of one episode's steps: ``coefficient`` at inflections, 1 elsewhere."""
    if not coefficient > 0:
        raise ValueError(f"the inflection coefficient must be > 0, got {coefficient}")
    return np.where(inflections(oracle_actions), np.float32(coefficient), np.float32(1.0)).astype(np.float32)


def inflection_coefficient(oracle_actions: Iterable[np.ndarray]) -> float:
    """1 / (the fraction of steps that are inflections) over episodes' oracle actions (or anything with an
    ``oracle_actions`` attribute, such as :class:`~signnav.training.data.EpisodeSequence`)."""
    steps = changes = 0
    for item in oracle_actions:
        actions = getattr(item, "oracle_actions", item)
        steps += len(actions)
        changes += int(inflections(actions).sum())
    if changes == 0:
        raise ValueError("inflection_coefficient needs at least one step")
    return steps / changes
