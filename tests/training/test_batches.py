"""Batches of whole episodes: cut with context, every loss step once an epoch, resumable to the same batch."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from signnav.errors import SignnavError
from signnav.training.batches import EpisodeBatches, Piece, cut_episode, episode_batches
from signnav.training.data import START_ACTION
from signnav.training.store import FrameStore
from signnav.training.weighting import inflection_coefficient, inflection_weights

LENGTHS = (3, 7, 12, 5, 9, 30, 4, 16, 2, 11)


@pytest.fixture(scope="module")
def store(tmp_path_factory, tiny_dataset, synthetic_sim, make_sequence) -> FrameStore:
    store = FrameStore(tmp_path_factory.mktemp("frames"), data=tiny_dataset, split="train", sim=synthetic_sim)
    store.add([make_sequence(i, n) for i, n in enumerate(LENGTHS)], tag="expert")
    return store


def test_a_long_episode_is_cut_with_its_context() -> None:
    assert cut_episode(0, 3, max_len=4, context=2) == [Piece(0, 0, 0, 3)]
    assert cut_episode(5, 10, max_len=4, context=2) == [
        Piece(5, 0, 0, 4),
        Piece(5, 2, 4, 6),
        Piece(5, 4, 6, 8),
        Piece(5, 6, 8, 10),
    ]
    assert cut_episode(1, 9, max_len=4) == [Piece(1, 0, 0, 4), Piece(1, 4, 4, 8), Piece(1, 8, 8, 9)]
    with pytest.raises(ValueError, match="context"):
        cut_episode(0, 9, max_len=4, context=4)


def test_an_epoch_trains_every_step_once(store) -> None:
    batches = episode_batches(
        store, batch_frames=24, rng=np.random.default_rng(0), max_len=8, context=3, epochs=1
    )
    trained: list[tuple[int, int]] = []
    for batch in batches:
        b, t = batch["mask"].shape
        assert b * t <= 24 or b == 1
        assert batch["rgb"].shape == (b, t, 3, 8, 8) and batch["rgb"].dtype == torch.uint8
        assert batch["depth"].shape == (b, t, 1, 8, 8) and batch["depth"].dtype == torch.float32
        assert batch["hint"].shape == (b, t, 3, 8, 8) and batch["hint_visible"].dtype == torch.bool
        assert batch["prev_action"].dtype == torch.int64 and batch["actions"].dtype == torch.int64
        assert bool((batch["loss_mask"] <= batch["mask"]).all()) and bool(
            (batch["weights"][~batch["loss_mask"]] == 0).all()
        )
        for i in range(b):
            steps = batch["first_step"][i].item() + torch.nonzero(batch["loss_mask"][i])[:, 0]
            trained += [(batch["episode_id"][i].item(), int(s)) for s in steps]
    assert sorted(trained) == [(e, s) for e, n in enumerate(LENGTHS) for s in range(n)]


def test_a_batch_holds_the_stored_steps_with_their_weights(store) -> None:
    coefficient = inflection_coefficient(store)
    batches = episode_batches(
        store, batch_frames=64, rng=np.random.default_rng(1), max_len=8, context=3, epochs=1
    )
    assert batches.coefficient == pytest.approx(coefficient)
    for batch in batches:
        for i in range(len(batch["mask"])):
            sequence = store[batch["episode_id"][i].item()]
            start, n = batch["first_step"][i].item(), int(batch["mask"][i].sum())
            steps = slice(start, start + n)
            assert np.array_equal(batch["rgb"][i, :n].numpy(), sequence.rgb[steps].transpose(0, 3, 1, 2))
            assert np.array_equal(
                batch["depth"][i, :n, 0].numpy(), sequence.depth[steps, ..., 0].astype(np.float32)
            )
            assert np.array_equal(batch["actions"][i, :n].numpy(), sequence.oracle_actions[steps])
            assert np.array_equal(batch["alternatives"][i, :n].numpy(), sequence.oracle_alternatives[steps])
            assert np.array_equal(batch["prev_action"][i, :n].numpy(), sequence.previous_actions[steps])
            context = 0 if start == 0 else 3
            assert batch["loss_mask"][i].tolist() == [False] * context + [True] * (n - context) + [False] * (
                len(batch["mask"][i]) - n
            )
            weights = inflection_weights(sequence.oracle_actions, coefficient)[steps]
            assert np.allclose(batch["weights"][i, context:n].numpy(), weights[context:])
            if start == 0:
                assert batch["prev_action"][i, 0].item() == START_ACTION
            assert not bool(batch["mask"][i, n:].any()) and not bool(batch["rgb"][i, n:].any())


def test_a_restored_iterator_gives_the_batches_an_uninterrupted_one_gives(store) -> None:
    def batches_of(iterator: EpisodeBatches, count: int) -> list[dict[str, torch.Tensor]]:
        return [next(iterator) for _ in range(count)]

    uninterrupted = episode_batches(
        store, batch_frames=20, rng=np.random.default_rng(7), max_len=8, context=2
    )
    per_epoch = uninterrupted.batches_in_epoch(0)
    expected = batches_of(uninterrupted, per_epoch + 4)  # into the second epoch
    first = episode_batches(store, batch_frames=20, rng=np.random.default_rng(7), max_len=8, context=2)
    seen = batches_of(first, 3)
    state = json.loads(json.dumps(first.state_dict()))  # as a checkpoint would keep it
    assert (state["epoch"], state["index"]) == (0, 3)
    resumed = EpisodeBatches.from_state(store, state)
    rest = batches_of(resumed, per_epoch + 1)
    assert resumed.epoch == 1
    for got, want in zip(seen + rest, expected, strict=True):
        assert got.keys() == want.keys()
        assert all(torch.equal(got[key], want[key]) for key in got)


def test_reading_ahead_gives_the_same_batches_and_a_state_that_is_not_ahead(store) -> None:
    plain = episode_batches(
        store, batch_frames=20, rng=np.random.default_rng(3), max_len=8, context=2, epochs=2
    )
    expected = list(plain)
    ahead = EpisodeBatches.from_state(store, {**plain.state_dict(), "epoch": 0, "index": 0}, prefetch=True)
    got = []
    for batch in ahead:
        got.append(batch)
        if len(got) == 3:  # a checkpoint here resumes at the fourth batch, not at the one read ahead
            resumed = EpisodeBatches.from_state(store, json.loads(json.dumps(ahead.state_dict())))
            assert torch.equal(next(resumed)["episode_id"], expected[3]["episode_id"])
    assert len(got) == len(expected) == 2 * plain.batches_in_epoch(0)
    for a, b in zip(got, expected, strict=True):
        assert all(torch.equal(a[key], b[key]) for key in a)


def test_the_order_depends_on_the_seed_not_on_the_order_of_adding(
    tmp_path, tiny_dataset, synthetic_sim, make_sequence, store
) -> None:
    backwards = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim, shard_episodes=3)
    backwards.add([make_sequence(i, n) for i, n in reversed(list(enumerate(LENGTHS)))], tag="expert")
    ours = episode_batches(store, batch_frames=20, rng=np.random.default_rng(3), max_len=8, epochs=1)
    theirs = episode_batches(backwards, batch_frames=20, rng=np.random.default_rng(3), max_len=8, epochs=1)
    for a, b in zip(ours, theirs, strict=True):
        assert all(torch.equal(a[key], b[key]) for key in a)
    other = episode_batches(store, batch_frames=20, rng=np.random.default_rng(4), max_len=8, epochs=1)
    assert [b["episode_id"].tolist() for b in other] != [
        b["episode_id"].tolist() for b in episode_batches(store, 20, np.random.default_rng(3), 8, epochs=1)
    ]


def test_a_state_of_another_store_is_refused(
    store, tmp_path, tiny_dataset, synthetic_sim, make_sequence
) -> None:
    state = episode_batches(store, batch_frames=20, rng=np.random.default_rng(0), max_len=8).state_dict()
    smaller = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim)
    smaller.add([make_sequence(0, 3)])
    with pytest.raises(SignnavError, match="store of 10 sequences, this one has 1"):
        EpisodeBatches.from_state(smaller, state)


def test_a_tag_limit_keeps_a_seeded_subset_of_that_tag_and_all_of_the_others(
    tmp_path, tiny_dataset, synthetic_sim, make_sequence
) -> None:
    mixed = FrameStore(tmp_path, data=tiny_dataset, split="train", sim=synthetic_sim)
    mixed.add([make_sequence(i, n) for i, n in enumerate(LENGTHS)], tag="expert")
    mixed.add([make_sequence(100 + i, 4) for i in range(3)], tag="dagger-1")

    def episodes(batches: EpisodeBatches) -> list[int]:
        return sorted(int(e) for batch in batches for e in batch["episode_id"][batch["first_step"] == 0])

    kept = episodes(EpisodeBatches(mixed, 24, 8, seed=5, context=3, epochs=1, tag_limits={"expert": 4}))
    assert [e for e in kept if e >= 100] == [100, 101, 102]
    experts = [e for e in kept if e < 100]
    assert len(experts) == 4 and set(experts) < set(range(len(LENGTHS)))
    # The subset is the seed's: the same again, another for another seed, and it survives a resume.
    again = EpisodeBatches(mixed, 24, 8, seed=5, context=3, epochs=1, tag_limits={"expert": 4})
    next(again)
    resumed = EpisodeBatches.from_state(mixed, json.loads(json.dumps(again.state_dict())))
    assert len(resumed.pieces) == len(again.pieces)
    assert [p.entry for p in resumed.pieces] == [p.entry for p in again.pieces]
    others = {
        tuple(e for e in episodes(EpisodeBatches(mixed, 24, 8, seed=s, epochs=1, tag_limits={"expert": 4})))
        for s in range(6)
    }
    assert len(others) > 1
    # A limit above the tag's size takes it whole.
    whole = EpisodeBatches(mixed, 24, 8, seed=5, epochs=1, tag_limits={"expert": 50})
    assert episodes(whole) == [*range(len(LENGTHS)), 100, 101, 102]
    with pytest.raises(ValueError, match="tag_limits"):
        EpisodeBatches(mixed, 24, 8, seed=5, tag_limits={"expert": 0})


def test_an_episode_filter_keeps_only_those_episodes_and_survives_a_resume(store) -> None:
    def episodes(batches: EpisodeBatches) -> list[int]:
        return sorted(int(e) for batch in batches for e in batch["episode_id"][batch["first_step"] == 0])

    only = [1, 4, 5, 9, 77]  # 77 is not stored
    batches = EpisodeBatches(store, 24, 8, seed=3, context=3, epochs=1, episodes=only)
    assert episodes(EpisodeBatches(store, 24, 8, seed=3, context=3, epochs=1, episodes=only)) == [1, 4, 5, 9]
    steps = sum(LENGTHS[e] for e in (1, 4, 5, 9))
    assert (
        sum(int(b["loss_mask"].sum()) for b in EpisodeBatches(store, 24, 8, 3, 3, epochs=1, episodes=only))
        == steps
    )
    next(batches)
    resumed = EpisodeBatches.from_state(store, json.loads(json.dumps(batches.state_dict())))
    assert [p.entry for p in resumed.pieces] == [p.entry for p in batches.pieces]
    # A state saved before the filter existed has no "episodes": it reads as every stored episode.
    old = batches.state_dict()
    del old["episodes"]
    assert episodes(EpisodeBatches.from_state(store, {**old, "index": 0})) == list(range(len(LENGTHS)))
    with pytest.raises(SignnavError, match="none of the 2 episodes given"):
        EpisodeBatches(store, 24, 8, seed=3, episodes=[50, 51])


@pytest.mark.parametrize("prefetch", [False, True])
def test_replicas_share_each_round_and_load_only_their_own_batch(store, monkeypatch, prefetch) -> None:
    plain = episode_batches(
        store, batch_frames=20, rng=np.random.default_rng(5), max_len=8, context=2, epochs=2
    )
    expected = list(plain)
    per_epoch = plain.batches_in_epoch(0)
    loaded: list[int] = []
    real_load = EpisodeBatches.load

    def load(self, pieces, mirrored=None):
        loaded.append(self.rank)
        return real_load(self, pieces, mirrored)

    monkeypatch.setattr(EpisodeBatches, "load", load)
    state = {**plain.state_dict(), "epoch": 0, "index": 0}
    replicas = [EpisodeBatches.from_state(store, state, prefetch, replica=(r, 3)) for r in range(3)]
    rounds = [list(r) for r in replicas]
    whole = [plain.batches_in_epoch(e) // 3 for e in (0, 1)]
    assert per_epoch % 3 and plain.batches_in_epoch(1) == per_epoch  # so a partial round is left
    assert [len(r) for r in rounds] == [sum(whole)] * 3  # a last, partial round of an epoch is left out
    assert loaded.count(0) == loaded.count(1) == loaded.count(2) == sum(whole)  # no other replica's batch
    wanted = [e * per_epoch + 3 * k for e in (0, 1) for k in range(whole[e])]  # each round's first batch
    for rank, got in enumerate(rounds):
        for batch, first in zip(got, wanted, strict=True):
            assert all(torch.equal(batch[key], expected[first + rank][key]) for key in batch)
    assert {(r.epoch, r.index) for r in replicas} == {(1, 3 * whole[1])}  # the same position in all
    with pytest.raises(ValueError, match="replica"):
        EpisodeBatches.from_state(store, state, replica=(3, 3))


def test_an_epoch_with_fewer_batches_than_replicas_is_an_error_not_zero_updates(store) -> None:
    plain = episode_batches(
        store, batch_frames=20, rng=np.random.default_rng(5), max_len=8, context=2, epochs=1
    )
    count = plain.batches_in_epoch(0)
    state = {**plain.state_dict(), "epoch": 0, "index": 0}
    with pytest.raises(
        SignnavError, match=f"an epoch has {count} batches, fewer than the {count + 1} replicas"
    ):
        EpisodeBatches.from_state(store, state, replica=(0, count + 1))  # up front, before any update
    assert len(list(EpisodeBatches.from_state(store, state, replica=(0, count)))) == 1  # one whole round


def _swap_turns(actions: np.ndarray) -> np.ndarray:
    return np.select([actions == 2, actions == 3], [3, 2], actions)


def test_a_mirrored_piece_is_the_stored_one_flipped_with_left_and_right_swapped(store) -> None:
    settings = dict(batch_frames=24, max_len=8, seed=5, context=3, epochs=1)
    plain = list(EpisodeBatches(store, **settings))
    mirrored = list(EpisodeBatches(store, **settings, mirror=1.0))
    assert len(plain) == len(mirrored)
    flipped_boxes = 0
    for a, b in zip(plain, mirrored, strict=True):
        for key in ("episode_id", "first_step", "mask", "loss_mask", "weights", "hint_visible"):
            assert torch.equal(a[key], b[key]), key  # the same pieces, the same inflection weights
        for key in ("rgb", "depth", "hint"):
            assert torch.equal(b[key], a[key].flip(-1)), key
        for key in ("actions", "alternatives", "prev_action"):
            assert np.array_equal(b[key].numpy(), _swap_turns(a[key].numpy())), key
        assert bool((b["prev_action"][:, 0][a["first_step"] == 0] == START_ACTION).all())
        visible = a["hint_visible"] & a["mask"]
        box, box_m = a["hint_box"][visible], b["hint_box"][visible]
        assert torch.allclose(box_m[:, 0], 1 - box[:, 2]) and torch.allclose(box_m[:, 2], 1 - box[:, 0])
        assert torch.equal(box_m[:, [1, 3, 4]], box[:, [1, 3, 4]])
        assert torch.equal(b["hint_box"][~visible], a["hint_box"][~visible])  # no hint: no box to flip
        flipped_boxes += len(box)
    assert flipped_boxes > 0


def test_mirroring_a_share_is_seeded_per_epoch_and_survives_a_resume(store) -> None:
    settings = dict(batch_frames=20, max_len=8, seed=9, context=2)
    uninterrupted = EpisodeBatches(store, **settings, mirror=0.5)
    plain = EpisodeBatches(store, **settings)
    per_epoch = uninterrupted.batches_in_epoch(0)
    expected = [next(uninterrupted) for _ in range(2 * per_epoch)]
    reference = [next(plain) for _ in range(2 * per_epoch)]

    def flipped(got: dict, want: dict) -> list[bool]:
        return [not torch.equal(got["rgb"][i], want["rgb"][i]) for i in range(len(got["rgb"]))]

    first, second = (
        [f for k in range(e * per_epoch, (e + 1) * per_epoch) for f in flipped(expected[k], reference[k])]
        for e in (0, 1)
    )
    assert 0 < sum(first) < len(first) and first != second  # some pieces, drawn afresh each epoch
    again = EpisodeBatches(store, **settings, mirror=0.5)
    for _ in range(3):
        next(again)
    resumed = EpisodeBatches.from_state(store, json.loads(json.dumps(again.state_dict())), prefetch=True)
    for got, want in zip([next(resumed) for _ in range(2 * per_epoch - 3)], expected[3:], strict=True):
        assert all(torch.equal(got[key], want[key]) for key in got)
    with pytest.raises(ValueError, match="mirror must be in"):
        EpisodeBatches(store, **settings, mirror=1.5)
