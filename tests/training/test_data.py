"""Expert collection: the recorded steps are the environment's, in any order, on any number of workers."""

from __future__ import annotations

import numpy as np
import pytest

from signnav.env.config import EnvConfig, sim_config
from signnav.env.data import Dataset
from signnav.env.signnav_env import SignNavEnv
from signnav.errors import SignnavError
from signnav.observation import OBSERVATION_KEYS
from signnav.runs.rollout import episode_seed
from signnav.training.data import START_ACTION, collect_expert, iter_sequences

SIM = sim_config(width=32, crop_size=16)


@pytest.fixture(scope="module")
def episode_ids(tiny_dataset) -> list[int]:
    """Three train episodes of each of the tiny preset's two train scenes, scenes interleaved."""
    episodes = Dataset(tiny_dataset).episodes("train")
    scenes: dict[str, list[int]] = {}
    for e in episodes:
        scenes.setdefault(e.scene_id, []).append(e.episode_id)
    first, second = list(scenes.values())[:2]
    return [first[0], second[0], first[1], second[1], first[2], second[2]]


@pytest.fixture(scope="module")
def expert(tiny_dataset, episode_ids):
    return collect_expert(tiny_dataset, "train", episode_ids, SIM)


def test_sequences_hold_what_the_environment_shows_along_the_oracle(
    tiny_dataset, episode_ids, expert
) -> None:
    env = SignNavEnv(EnvConfig(str(tiny_dataset), "train", sim=SIM))
    assert [s.episode_id for s in expert] == episode_ids
    for sequence in expert[:4]:
        episode = env.episode_list[env.index_of(sequence.episode_id)]
        observation, info = env.reset(
            seed=episode_seed(0, episode), options={"episode_id": episode.episode_id}
        )
        assert sequence.scene_id == episode.scene_id
        for t in range(len(sequence)):
            for key in OBSERVATION_KEYS:
                stored, shown = sequence.observation(t)[key], observation[key]
                if key == "depth":  # stored as float16
                    shown = shown.astype(np.float16).astype(np.float32)
                assert np.array_equal(stored, shown), (sequence.episode_id, t, key)
            assert sequence.oracle_actions[t] == info["oracle_action"]
            assert sequence.oracle_alternatives[t] == env.sim.oracle_alternative()
            observation, _, terminated, truncated, info = env.step(int(sequence.actions[t]))
            assert (terminated or truncated) == (t == len(sequence) - 1)


def test_the_experts_second_opinion_goes_forward_where_it_turns(expert) -> None:
    """On these episodes, where the two differ, the expert turns and its second opinion (15 degrees of heading
    slack) keeps the heading (where straight on were blocked it could be the other turn); they do differ."""
    differ = 0
    for sequence in expert:
        where = sequence.oracle_alternatives != sequence.oracle_actions
        assert set(sequence.oracle_actions[where].tolist()) <= {2, 3}
        assert set(sequence.oracle_alternatives[where].tolist()) <= {1}
        differ += int(where.sum())
    assert differ > 0


def test_teacher_forcing_executes_the_oracle_and_records_the_previous_action(expert) -> None:
    for sequence in expert:
        assert np.array_equal(sequence.actions, sequence.oracle_actions)
        assert sequence.previous_actions[0] == START_ACTION
        assert np.array_equal(sequence.previous_actions[1:], sequence.actions[:-1])
        assert sequence.actions[-1] == 0  # the oracle stops at the goal on the tiny preset
    first = expert[0]
    shapes = {
        "rgb": ((len(first), 32, 32, 3), np.uint8),
        "depth": ((len(first), 32, 32, 1), np.float16),
        "hint": ((len(first), 16, 16, 3), np.uint8),
        "hint_box": ((len(first), 5), np.float32),
        "hint_visible": ((len(first),), np.uint8),
        "oracle_actions": ((len(first),), np.uint8),
    }
    for key, (shape, dtype) in shapes.items():
        value = getattr(first, key)
        assert value.shape == shape and value.dtype == dtype, key
    assert any(s.hint_visible.any() for s in expert)  # some step reads a sign


def test_the_same_inputs_give_the_same_arrays_in_any_order_and_chunking(
    tiny_dataset, episode_ids, expert
) -> None:
    backwards = collect_expert(tiny_dataset, "train", episode_ids[::-1], SIM)
    assert all(a.same_as(b) for a, b in zip(expert, backwards[::-1], strict=True))
    one_by_one = {
        s.episode_id: s for s in iter_sequences(tiny_dataset, "train", episode_ids, SIM, chunk_episodes=1)
    }
    assert all(s.same_as(one_by_one[s.episode_id]) for s in expert)


def test_two_workers_give_the_same_arrays(tiny_dataset, episode_ids, expert) -> None:
    parallel = collect_expert(tiny_dataset, "train", episode_ids[:4], SIM, workers=2)
    assert all(a.same_as(b) for a, b in zip(expert[:4], parallel, strict=True))


def test_unknown_or_repeated_episodes_fail(tiny_dataset, episode_ids) -> None:
    with pytest.raises(SignnavError, match="no episode with id 123456"):
        collect_expert(tiny_dataset, "train", [123456], SIM)
    with pytest.raises(SignnavError, match="repeats"):
        collect_expert(tiny_dataset, "train", [episode_ids[0]] * 2, SIM)


def test_collection_does_not_load_torch() -> None:
    import subprocess
    import sys

    modules = (
        "signnav.training.data, signnav.training.store, signnav.training.dagger, signnav.training.weighting"
    )
    code = f"import sys, {modules}; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"  # a collection worker loads torch only if its policy does


def test_collected_sequences_come_back_from_a_store(tmp_path, tiny_dataset, expert) -> None:
    from signnav.training.store import FrameStore

    store = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=SIM, shard_episodes=4)
    store.add(iter(expert), tag="expert")
    assert len(store) == len(expert) and store.frames == sum(len(s) for s in expert)
    assert all(a.same_as(b) for a, b in zip(store, expert, strict=True))
