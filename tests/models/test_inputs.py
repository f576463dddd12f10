from __future__ import annotations

import numpy as np
import pytest
import torch

from signnav.env.config import sim_config
from signnav.env.signnav_env import observation_space
from signnav.models import START_ACTION, StartModel, batch_from_observations, previous_actions


def _observations(count: int, seed: int) -> list[dict]:
    space = observation_space(sim_config(width=32, crop_size=16))
    space.seed(seed)
    return [space.sample() for _ in range(count)]


def test_episodes_become_a_padded_batch():
    episodes = [_observations(4, seed=0), _observations(2, seed=1)]
    batch = batch_from_observations(episodes, [[1, 2, 3, 0], [3]])
    assert batch.shape == (2, 4)
    assert batch.rgb.shape == (2, 4, 3, 32, 32) and batch.rgb.dtype == torch.uint8
    assert batch.depth.shape == (2, 4, 1, 32, 32) and batch.depth.dtype == torch.float32
    assert batch.hint.shape == (2, 4, 3, 16, 16) and batch.hint_box.shape == (2, 4, 5)
    assert batch.mask.tolist() == [[True] * 4, [True, True, False, False]]
    assert batch.prev_action.tolist() == [
        [START_ACTION, 1, 2, 3],
        [START_ACTION, 3, START_ACTION, START_ACTION],
    ]
    first = episodes[1][1]
    assert np.array_equal(batch.rgb[1, 1].permute(1, 2, 0).numpy(), first["rgb"])
    assert np.array_equal(batch.depth[1, 1, 0].numpy(), first["depth"][..., 0])
    assert bool(batch.hint_visible[1, 1]) == bool(first["hint_visible"])


def test_one_step_of_one_agent_and_of_a_vector_env(tiny_config):
    observations = _observations(3, seed=2)
    single = batch_from_observations(observations[0], 2)
    assert single.shape == (1, 1) and single.prev_action.tolist() == [[2]]
    stacked = {k: np.stack([o[k] for o in observations]) for k in observations[0]}
    vector = batch_from_observations(stacked, [START_ACTION, 0, 1])
    assert vector.shape == (3, 1) and torch.equal(vector.rgb[0], single.rgb[0])
    model = StartModel(tiny_config()).eval()
    logits, _ = model.step(model.new_state(3), vector)
    assert logits.shape == (3, 4)


def test_bad_actions_are_refused():
    episodes = [_observations(3, seed=0)]
    with pytest.raises(ValueError, match="3 observations but 1 actions"):
        batch_from_observations(episodes, [[1]])
    with pytest.raises(ValueError, match="actions must be in 0..4"):
        batch_from_observations(episodes, [[1, 7]])
    with pytest.raises(ValueError, match="3 observations but 2 previous"):
        batch_from_observations({k: np.stack([o[k] for o in episodes[0]]) for k in episodes[0][0]}, [0, 1])


def test_previous_actions_shift_right():
    assert previous_actions(torch.tensor([[1, 2, 3]])).tolist() == [[START_ACTION, 1, 2]]
