"""An agent sees what a robot would: the destination's name and observations; only the oracle gets more."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from signnav.agents import make_agent
from signnav.env.signnav_env import SignNavEnv
from signnav.observation import OBSERVATION_KEYS
from signnav.runs.parallel import map_chunks, scene_chunks
from signnav.runs.rollout import episode_seed, run_episode


class _Spy:
    """Records everything it is given; walks forward, then stops."""

    def __init__(self) -> None:
        self.resets: list[tuple] = []
        self.seen: list[dict] = []

    def reset(self, destination, seed=None) -> None:
        self.resets.append((destination, seed))

    def act(self, observation) -> int:
        self.seen.append(observation)
        return 1 if len(self.seen) < 4 else 0


def test_a_plain_agent_gets_only_the_destination_and_observations(tiny_dataset: Path) -> None:
    env = SignNavEnv(tiny_dataset, split="val_seen")
    episode = env.episode_list[2]
    spy = _Spy()
    rollout = run_episode(env, spy, episode.episode_id, seed=5)
    ((destination, seed),) = spy.resets
    assert destination == episode.goal.place and isinstance(destination, str)
    assert seed == episode_seed(5, episode)
    assert len(spy.seen) == 4 and rollout.actions == [1, 1, 1, 0]
    for observation in spy.seen:
        assert set(observation) == set(OBSERVATION_KEYS)
        assert all(isinstance(v, (np.ndarray, int, np.integer)) for v in observation.values())


def test_the_oracle_is_given_the_episode_and_info_by_its_own_path(tiny_dataset: Path) -> None:
    env = SignNavEnv(tiny_dataset, split="val_seen")
    episode = env.episode_list[0]
    oracle = make_agent("oracle")
    rollout = run_episode(env, oracle, episode.episode_id)
    assert oracle.episode is episode and rollout.success
    assert not hasattr(oracle, "act") and not hasattr(oracle, "reset")


def test_episode_seeds_differ_by_episode_and_run_seed(tiny_dataset: Path) -> None:
    env = SignNavEnv(tiny_dataset, split="val_seen")
    a, b = env.episode_list[:2]
    assert episode_seed(0, a) == episode_seed(0, a)
    assert len({episode_seed(0, a), episode_seed(0, b), episode_seed(1, a)}) == 3


def _square(job: list[int]) -> list[int]:
    return [j * j for j in job]


def test_the_parallel_map_gives_every_result_in_processes_as_here(tiny_dataset: Path) -> None:
    env = SignNavEnv(tiny_dataset, split="train")
    chunks = scene_chunks(env.episode_list, size=5)
    assert all(len(c) <= 5 for c in chunks)
    by_id = {e.episode_id: e.scene_id for e in env.episode_list}
    assert all(len({by_id[i] for i in c}) == 1 for c in chunks)  # one scene a chunk
    assert sorted(i for c in chunks for i in c) == sorted(by_id)
    here = sorted(map_chunks(_square, chunks))
    assert sorted(map_chunks(_square, chunks, workers=2)) == here == sorted(i * i for i in by_id)
