"""DAgger collection: the mixture of expert and policy, the expert's labels at every visited state."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from signnav.env.config import EnvConfig, sim_config
from signnav.env.data import Dataset
from signnav.env.signnav_env import SignNavEnv
from signnav.errors import SignnavError
from signnav.runs.rollout import episode_seed
from signnav.training.dagger import beta, collect_dagger
from signnav.training.data import START_ACTION, collect_expert

SIM = sim_config(width=32, crop_size=16, max_steps=40)
TURN_LEFT = 2


@dataclass
class ConstantPolicy:
    """Always the same action; remembers what it was shown."""

    action: int = TURN_LEFT
    resets: list[int] = field(default_factory=list)
    calls: list[tuple[tuple[int, ...], np.ndarray]] = field(default_factory=list)

    def reset(self, n_envs: int) -> None:
        self.resets.append(n_envs)

    def act(self, observations, previous_actions):
        self.calls.append((observations["rgb"].shape, previous_actions.copy()))
        return np.full(len(previous_actions), self.action, dtype=np.int64)


@dataclass
class Factory:
    """Makes the policy (in the worker) and keeps it, so that the test can look at it."""

    action: int = TURN_LEFT
    made: list[ConstantPolicy] = field(default_factory=list)

    def __call__(self) -> ConstantPolicy:
        self.made.append(ConstantPolicy(self.action))
        return self.made[-1]


@pytest.fixture(scope="module")
def episode_ids(tiny_dataset) -> list[int]:
    return [e.episode_id for e in Dataset(tiny_dataset).episodes("train")][:3]


def test_beta_is_p_to_the_iteration() -> None:
    assert beta(0) == 1.0 and beta(1) == 0.75 and beta(2) == pytest.approx(0.5625)
    assert beta(10) == pytest.approx(0.75**10) and beta(3, p=0.5) == 0.125
    with pytest.raises(ValueError, match="iteration"):
        beta(-1)


def test_beta_one_gives_the_expert_sequences(tiny_dataset, episode_ids) -> None:
    factory = Factory()
    mixed = collect_dagger(tiny_dataset, "train", episode_ids, SIM, factory, beta=1.0, seed=5)
    expert = collect_expert(tiny_dataset, "train", episode_ids, SIM, seed=5)
    assert all(a.same_as(b) for a, b in zip(mixed, expert, strict=True))


def test_beta_zero_executes_the_policy_and_labels_with_the_oracle(tiny_dataset, episode_ids) -> None:
    factory = Factory()
    sequences = collect_dagger(tiny_dataset, "train", episode_ids, SIM, factory, beta=0.0, seed=5)
    env = SignNavEnv(EnvConfig(str(tiny_dataset), "train", sim=SIM))
    for sequence in sequences:
        assert np.all(sequence.actions == TURN_LEFT)
        assert sequence.previous_actions[0] == START_ACTION
        episode = env.episode_list[env.index_of(sequence.episode_id)]
        _, info = env.reset(seed=episode_seed(5, episode), options={"episode_id": episode.episode_id})
        assert len(sequence) == info["max_steps"] == 40  # turning on the spot: truncated at the limit
        labels, seconds = [], []
        for action in sequence.actions:
            labels.append(info["oracle_action"])
            seconds.append(env.sim.oracle_alternative())  # the second opinion, at the policy's states too
            _, _, _, truncated, info = env.step(int(action))
        assert truncated and np.array_equal(sequence.oracle_actions, labels)
        assert np.array_equal(sequence.oracle_alternatives, seconds)
        assert len(set(labels)) > 1  # the oracle turns back towards the goal at some point
    (policy,) = factory.made  # one chunk: the episodes are of one scene
    assert policy.resets == [3]
    first_shape, first_previous = policy.calls[0]
    assert first_shape == (3, 32, 32, 3) and first_previous.tolist() == [START_ACTION] * 3
    assert policy.calls[1][1].tolist() == [TURN_LEFT] * 3 and len(policy.calls) == 40


def test_a_mixture_is_the_same_for_the_same_seed(tiny_dataset, episode_ids) -> None:
    one = collect_dagger(tiny_dataset, "train", episode_ids, SIM, Factory(), beta=0.5, seed=1)
    two = collect_dagger(tiny_dataset, "train", episode_ids, SIM, Factory(), beta=0.5, seed=1)
    other = collect_dagger(tiny_dataset, "train", episode_ids, SIM, Factory(), beta=0.5, seed=2)
    assert all(a.same_as(b) for a, b in zip(one, two, strict=True))
    assert not all(a.same_as(b) for a, b in zip(one, other, strict=True))
    for sequence in one:
        from_oracle = sequence.actions == sequence.oracle_actions
        assert np.all(from_oracle | (sequence.actions == TURN_LEFT))
    executed = np.concatenate([s.actions for s in one])
    oracle = np.concatenate([s.oracle_actions for s in one])
    assert 0 < np.mean((executed == TURN_LEFT) & (oracle != TURN_LEFT)) < 1


def test_bad_policies_and_betas_fail(tiny_dataset, episode_ids) -> None:
    with pytest.raises(SignnavError, match=r"actions must be in 0\.\.3"):
        collect_dagger(tiny_dataset, "train", episode_ids[:1], SIM, Factory(action=7), beta=0.0)
    with pytest.raises(SignnavError, match="beta must be in"):
        collect_dagger(tiny_dataset, "train", episode_ids[:1], SIM, Factory(), beta=1.5)


def test_off_path_m_ends_an_episode_at_the_step_that_strays_that_far(tiny_dataset, episode_ids) -> None:
    """Walking straight on (the policy's MOVE_FORWARD at every step) leaves the reference path; with
    ``off_path_m`` each episode ends at the first step that takes it further than that, and not before."""
    limit = 0.6
    walks = collect_dagger(tiny_dataset, "train", episode_ids, SIM, Factory(action=1), beta=0.0, seed=5)
    cut = collect_dagger(
        tiny_dataset, "train", episode_ids, SIM, Factory(action=1), beta=0.0, seed=5, off_path_m=limit
    )
    env = SignNavEnv(EnvConfig(str(tiny_dataset), "train", sim=SIM))
    strayed = 0
    for whole, sequence in zip(walks, cut, strict=True):
        episode = env.episode_list[env.index_of(sequence.episode_id)]
        env.reset(seed=episode_seed(5, episode), options={"episode_id": episode.episode_id})
        distances = []
        for action in whole.actions:
            env.step(int(action))
            distances.append(env.sim.distance_to_path())
        far = [t for t, d in enumerate(distances) if d > limit]
        expected = far[0] + 1 if far else len(whole)
        assert len(sequence) == expected, (sequence.episode_id, len(sequence), expected)
        for key, value in sequence.arrays.items():  # the steps kept are the whole walk's first ones
            assert np.array_equal(value, getattr(whole, key)[: len(sequence)]), key
        strayed += bool(far)
    assert strayed > 0  # some walk does leave the path
    with pytest.raises(SignnavError, match="off_path_m must be"):
        collect_dagger(tiny_dataset, "train", episode_ids[:1], SIM, Factory(), beta=0.0, off_path_m=0.0)
