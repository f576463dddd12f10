"""DAgger collection: the mixture of expert and policy, the expert's labels at every visited state."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
from tests.conftest import TINY_MODEL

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


@dataclass
class ScriptedAgent:
    """A deployed agent's outline (:class:`~signnav.training.data.AgentPolicy`): ``explore`` steps of its
    own (turning left, the model not fed), then the model's (``action``), the rest another's after
    ``hand_over`` steps. It logs every action taken, told or its own."""

    explore: int = 2
    hand_over: int = 12
    action: int = 1  # MOVE_FORWARD
    taken: list[list[int]] = field(default_factory=list)
    told: list[int] = field(default_factory=list)
    model_saw_frame: bool = False
    handed_over: bool = False
    seeds: list[int | None] = field(default_factory=list)

    def reset(self, destination: str, seed: int | None = None) -> None:
        self.taken.append([])
        self.seeds.append(seed)
        self.model_saw_frame = self.handed_over = False

    def act(self, observation) -> int:
        steps = len(self.taken[-1])
        self.handed_over = steps >= self.hand_over
        self.model_saw_frame = self.explore <= steps < self.hand_over
        action = self.action if self.model_saw_frame else TURN_LEFT
        self.taken[-1].append(action)
        return action

    def executed(self, action: int) -> None:
        self.told.append(action)
        self.taken[-1][-1] = action


@dataclass
class AgentFactory:
    made: list[ScriptedAgent] = field(default_factory=list)
    explore: int = 2

    def __call__(self) -> ScriptedAgent:
        self.made.append(ScriptedAgent(explore=self.explore))
        return self.made[-1]


def _agent_collection(tiny_dataset, episode_ids, factory, beta, seed=5, workers=1, chunk_episodes=16):
    """An agent's collection's sequences in the order of ``episode_ids`` (those it left out absent)."""
    from signnav.training.data import iter_sequences

    stream = iter_sequences(
        tiny_dataset,
        "train",
        episode_ids,
        SIM,
        workers=workers,
        seed=seed,
        beta=beta,
        policy_factory=factory,
        agent=True,
        chunk_episodes=chunk_episodes,
    )
    by_id = {s.episode_id: s for s in stream}
    return [by_id[i] for i in episode_ids if i in by_id]


def test_an_agent_collects_the_models_frames_up_to_the_hand_over(tiny_dataset, episode_ids) -> None:
    """DAgger by the deployed agent: the episodes run one at a time with the agent's own steps before the
    model's (not recorded), the model's recorded with the oracle's labels at the states reached, the first
    with START_ACTION before it; the episode ends at the hand-over."""
    factory = AgentFactory()
    sequences = _agent_collection(tiny_dataset, episode_ids, factory, beta=0.0)
    (agent,) = factory.made  # one chunk: the episodes are of one scene, one agent, reset per episode
    assert len(agent.taken) == len(sequences) == 3
    env = SignNavEnv(EnvConfig(str(tiny_dataset), "train", sim=SIM))
    for sequence, taken, seed in zip(sequences, agent.taken, agent.seeds, strict=True):
        episode = env.episode_list[env.index_of(sequence.episode_id)]
        assert seed == episode_seed(5, episode)  # the agent is seeded as signnav eval seeds it
        _, info = env.reset(seed=seed, options={"episode_id": episode.episode_id})
        labels, frames, ended = [], [], False
        for t, action in enumerate(taken):
            if t >= agent.hand_over:
                break
            if t >= agent.explore:
                labels.append(info["oracle_action"])
                frames.append(env.sim.frame()[0].copy())
            observation, _, terminated, truncated, info = env.step(int(action))
            ended = terminated or truncated
            if ended:
                break
        assert ended or len(taken) == agent.hand_over + 1  # the hand-over's act, then no step
        assert len(sequence) == len(labels) > 0
        assert sequence.previous_actions[0] == START_ACTION
        assert np.array_equal(sequence.previous_actions[1:], sequence.actions[:-1])
        assert np.all(sequence.actions == 1) and np.array_equal(sequence.oracle_actions, labels)
        assert np.array_equal(sequence.rgb, np.stack(frames))  # the model's frames, not the explorer's
    assert agent.told == []  # beta 0: nothing overridden


def test_an_agent_collection_mixes_in_the_oracle_and_is_the_same_for_the_same_seed(
    tiny_dataset, episode_ids
) -> None:
    factory = AgentFactory()
    expert = _agent_collection(tiny_dataset, episode_ids, factory, beta=1.0)
    for sequence in expert:  # beta 1: every recorded step the oracle's, the agent told where it differs
        assert np.array_equal(sequence.actions, sequence.oracle_actions)
    told = factory.made[0].told  # in the episodes' order: the oracle's action at each step that differed
    assert 0 < len(told) <= sum(len(s) for s in expert)
    assert told == [
        int(s.oracle_actions[t]) for s in expert for t in range(len(s)) if s.oracle_actions[t] != 1
    ]
    one = _agent_collection(tiny_dataset, episode_ids, AgentFactory(), beta=0.5)
    two = _agent_collection(tiny_dataset, episode_ids, AgentFactory(), beta=0.5, workers=2, chunk_episodes=1)
    assert all(a.same_as(b) for a, b in zip(one, two, strict=True))
    executed = np.concatenate([s.actions for s in one])
    oracle = np.concatenate([s.oracle_actions for s in one])
    assert np.all((executed == oracle) | (executed == 1)) and 0 < np.mean(executed != oracle) < 1
    # An episode the model saw no frame of (the agent explores to the hand-over) adds nothing.
    assert _agent_collection(tiny_dataset, episode_ids, AgentFactory(explore=20), beta=0.0) == []


@dataclass
class WatchedStartAgent:
    """Makes the real START agent (tiny random model) with short look-again and hand-over, and logs what its
    model is fed at every step: the previous action and the frame (picklable only for one worker)."""

    checkpoint: str
    fed: list[list[tuple[int, np.ndarray]]] = field(default_factory=list)

    def __call__(self):
        from signnav.agents.start import StartAgent

        agent = StartAgent(self.checkpoint, look_again=2, hand_over=10)
        policy, real_act, real_reset = agent.policy, agent.policy.act, agent.reset

        def act(observation):
            self.fed[-1].append((int(policy._previous), observation["rgb"].copy()))
            return real_act(observation)

        def reset(destination, seed=None):
            self.fed.append([])
            real_reset(destination, seed)

        policy.act, agent.reset = act, reset
        return agent


def test_a_start_agent_collection_records_what_its_model_was_fed(tiny_dataset, episode_ids, tmp_path) -> None:
    """With the real agent (the rule agent exploring, look-again circles, the wall reflex, the hand-over and
    the oracle mixed in), each recorded step is a frame the model was fed, with the previous action it was
    fed, and no other: the sequences are the model's own histories."""
    torch = pytest.importorskip("torch")
    from signnav.models import StartModel, save_checkpoint, start_config

    torch.manual_seed(0)
    path = tmp_path / "tiny.safetensors"
    save_checkpoint(path, StartModel(start_config("small", **TINY_MODEL)))
    ids = [e.episode_id for e in Dataset(tiny_dataset).episodes("train")][:6]
    factory = WatchedStartAgent(str(path))
    sequences = {s.episode_id: s for s in _agent_collection(tiny_dataset, ids, factory, beta=0.5)}
    assert sequences and len(factory.fed) == len(ids)
    for episode_id, fed in zip(ids, factory.fed, strict=True):
        if episode_id not in sequences:
            assert fed == []  # the model saw no frame of it
            continue
        sequence = sequences[episode_id]
        assert len(sequence) == len(fed) <= 10
        assert [p for p, _ in fed] == sequence.previous_actions.tolist()
        assert np.array_equal(np.stack([f for _, f in fed]), sequence.rgb)
