"""Inflection weighting against hand-computed cases (Wijmans et al. 2019; VLN-CE's coefficient)."""

from __future__ import annotations

import numpy as np
import pytest

from signnav.training.weighting import inflection_coefficient, inflection_weights, inflections


def test_a_change_of_the_oracle_action_and_the_first_step_are_inflections() -> None:
    actions = np.array([1, 1, 1, 2, 2, 1, 0])
    assert inflections(actions).tolist() == [True, False, False, True, False, True, True]
    weights = inflection_weights(actions, 3.2)
    assert weights.dtype == np.float32
    assert weights.tolist() == pytest.approx([3.2, 1, 1, 3.2, 1, 3.2, 3.2])


def test_one_step_and_no_steps() -> None:
    assert inflection_weights(np.array([0]), 2.0).tolist() == [2.0]
    assert inflection_weights(np.array([], dtype=np.uint8), 2.0).tolist() == []


def test_the_coefficient_is_one_over_the_fraction_of_inflections(make_sequence) -> None:
    # 1 inflection in the first 4 steps, 2 in the next 2: 3 of 6 steps
    assert inflection_coefficient([np.array([1, 1, 1, 1]), np.array([2, 3])]) == pytest.approx(2.0)
    # a hallway: 1 inflection in 10 steps, and a turn then a STOP: 3 in 3
    assert inflection_coefficient([np.array([1] * 10), np.array([2, 1, 0])]) == pytest.approx(13 / 4)
    sequence = make_sequence(0, 12)
    expected = len(sequence) / inflections(sequence.oracle_actions).sum()
    assert inflection_coefficient([sequence]) == pytest.approx(expected)


def test_bad_inputs_fail() -> None:
    with pytest.raises(ValueError, match="coefficient"):
        inflection_weights(np.array([1, 2]), 0.0)
    with pytest.raises(ValueError, match="at least one step"):
        inflection_coefficient([])
