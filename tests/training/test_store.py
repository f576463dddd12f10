"""The frame store: what goes in comes out, across reopening; it refuses data of another source."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import numpy as np
import pytest

from signnav.env.config import sim_config
from signnav.errors import SignnavError
from signnav.training.data import ACTION_KEYS
from signnav.training.store import FrameStore


def test_sequences_come_back_equal_after_reopening(
    tmp_path, tiny_dataset, synthetic_sim, make_sequence
) -> None:
    sequences = [make_sequence(i, 5 + i) for i in range(5)]
    store = FrameStore(
        tmp_path / "frames", data=tiny_dataset, split="train", sim=synthetic_sim, shard_episodes=2
    )
    assert store.add(sequences, tag="expert") == 5
    assert len(sorted((tmp_path / "frames" / "shards").glob("*.npz"))) == 3
    again = FrameStore(tmp_path / "frames")
    assert again.sim == synthetic_sim and again.split == "train"
    assert len(again) == 5 and again.frames == sum(len(s) for s in sequences)
    for stored, original in zip(again, sequences, strict=True):
        assert stored.same_as(original)
    assert again[3].same_as(sequences[3])
    assert np.array_equal(again.oracle_actions(2), sequences[2].oracle_actions)
    arrays = again.action_arrays(4)
    assert sorted(arrays) == sorted(ACTION_KEYS)
    for key, values in arrays.items():
        assert np.array_equal(values, getattr(sequences[4], key)), key
    assert [e.episode_id for e in again.entries] == [0, 1, 2, 3, 4]
    assert again.episode_ids("expert") == {0, 1, 2, 3, 4} and again.tags == ["expert"]


def test_an_episode_is_stored_once_per_tag(tmp_path, tiny_dataset, synthetic_sim, make_sequence) -> None:
    store = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim)
    store.add([make_sequence(7, 4)], tag="expert")
    with pytest.raises(SignnavError, match="episode 7 is already in the store under tag 'expert'"):
        store.add([make_sequence(7, 4)], tag="expert")
    store.add([make_sequence(7, 6, seed=1)], tag="dagger-1")
    assert len(store) == 2 and store.tags == ["expert", "dagger-1"]
    assert store.episode_ids("dagger-1") == {7} and len(store[1]) == 6


def test_a_stopped_add_keeps_its_finished_shards(
    tmp_path, tiny_dataset, synthetic_sim, make_sequence
) -> None:
    def collection():
        for i in range(5):
            if i == 3:
                raise KeyboardInterrupt
            yield make_sequence(i, 3)

    store = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim, shard_episodes=2)
    with pytest.raises(KeyboardInterrupt):
        store.add(collection())
    resumed = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim, shard_episodes=2)
    assert resumed.episode_ids("expert") == {0, 1}
    todo = [i for i in range(5) if i not in resumed.episode_ids("expert")]
    resumed.add(make_sequence(i, 3) for i in todo)
    assert sorted(e.episode_id for e in FrameStore(tmp_path).entries) == [0, 1, 2, 3, 4]


def test_the_store_refuses_another_source(tmp_path, tiny_dataset, synthetic_sim, make_sequence) -> None:
    FrameStore(tmp_path / "frames", data=tiny_dataset, split="train", sim=synthetic_sim)
    with pytest.raises(SignnavError, match=r"another SimConfig \(camera.height: stored 8, given 16"):
        FrameStore(
            tmp_path / "frames", data=tiny_dataset, split="train", sim=sim_config(width=16, crop_size=8)
        )
    with pytest.raises(SignnavError, match="holds split 'train', not 'val_seen'"):
        FrameStore(tmp_path / "frames", data=tiny_dataset, split="val_seen", sim=synthetic_sim)
    other = tmp_path / "other"
    other.mkdir()
    manifest = json.loads((tiny_dataset / "manifest.json").read_text())
    manifest["seed"] = 4
    (other / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(SignnavError, match="collected from another dataset"):
        FrameStore(tmp_path / "frames", data=other, split="train", sim=synthetic_sim)
    with pytest.raises(SignnavError, match="no frame store here"):
        FrameStore(tmp_path / "nothing")


def test_a_sequence_of_other_shapes_is_refused(tmp_path, tiny_dataset, synthetic_sim, make_sequence) -> None:
    store = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=replace(synthetic_sim))
    sequence = make_sequence(0, 3)
    wrong = replace(sequence, depth=sequence.depth.astype(np.float32))
    with pytest.raises(SignnavError, match="depth is float32"):
        store.add([wrong])
    assert len(store) == 0


def test_a_store_of_another_version_says_what_to_do(tmp_path, tiny_dataset, synthetic_sim) -> None:
    FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim)
    index = json.loads((tmp_path / "index.json").read_text())
    index["version"] = 99
    (tmp_path / "index.json").write_text(json.dumps(index))
    with pytest.raises(SignnavError, match="collect again into a new folder"):
        FrameStore(tmp_path)


def test_a_missing_shard_is_named(tmp_path, tiny_dataset, synthetic_sim, make_sequence) -> None:
    store = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim)
    store.add([make_sequence(0, 3)])
    shutil.rmtree(tmp_path / "shards")
    with pytest.raises(SignnavError, match="a shard of the frame store is missing"):
        store[0]


def test_describe_counts_bytes_per_frame(tmp_path, tiny_dataset, synthetic_sim, make_sequence) -> None:
    store = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim)
    store.add([make_sequence(0, 10), make_sequence(1, 6)])
    description = store.describe()
    assert description["sequences"] == 2 and description["frames"] == 16
    assert description["raw_bytes_per_frame"]["rgb"] == 8 * 8 * 3
    assert description["raw_bytes_per_frame"]["depth"] == 8 * 8 * 2
    files = sum(p.stat().st_size for p in tmp_path.rglob("*") if p.is_file())
    assert description["bytes"] == files and description["bytes_per_frame"] == pytest.approx(
        files / 16, abs=0.1
    )


def test_a_store_written_before_second_opinions_reads_the_experts_action_there(
    tmp_path, tiny_dataset, synthetic_sim, make_sequence
) -> None:
    """A shard from before ``oracle_alternatives`` was recorded (no such members, no flag in the index)
    still reads, its second opinions the expert's own actions; the store says it lacks them."""
    sequences = [make_sequence(i, 6) for i in range(3)]
    assert any(not np.array_equal(s.oracle_alternatives, s.oracle_actions) for s in sequences)
    store = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim)
    store.add(sequences)
    assert store.alternatives_recorded
    shard = tmp_path / "shards" / store.entries[0].shard
    with np.load(shard) as old:
        kept = {name: old[name] for name in old.files if not name.endswith(".oracle_alternatives")}
    np.savez(shard, **kept)
    index = json.loads((tmp_path / "index.json").read_text())
    del index["shards"][0]["alternatives"]
    del index["sim"]["oracle"]["alternative_slack"]  # its SimConfig had no such field either
    (tmp_path / "index.json").write_text(json.dumps(index))
    again = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim)  # resumes
    assert not again.alternatives_recorded
    for stored, original in zip(again, sequences, strict=True):
        assert np.array_equal(stored.oracle_alternatives, original.oracle_actions)
        assert np.array_equal(stored.rgb, original.rgb) and np.array_equal(stored.actions, original.actions)
