"""Training batches of whole episodes from a frame store, as torch tensors, resumable to the same batch.

A model with a causal temporal window of k steps (START's temporal transformer) trains on whole episodes:
each batch holds B episode pieces of up to ``max_len`` steps, padded at their end to the batch's longest.
An episode longer than ``max_len`` is cut into pieces; a piece after the first starts with the ``context``
steps before it (k - 1 for a window of k), which the model sees but whose loss is masked out, so that every
step is trained once and with its whole window. Pieces of about the same length are grouped so that a
batch holds about ``batch_frames`` steps, padding included.

With ``mirror``, a share of the pieces is taught as the building's mirror image: frames, depth and the hint
crop flipped left to right, the hint's box with them, and LEFT and RIGHT swapped in the targets, the second
opinions and the past actions (a left arrow's mirror image is a right arrow, so a mirrored episode is one of
a mirrored building; :func:`signnav.models.policy.mirrored` is the same flip of one observation). Which
pieces, like the order, is a pure function of the seed and the epoch.

The order is a pure function of a seed (drawn once from the ``rng`` given) and the epoch, so the iterator's
position (:meth:`EpisodeBatches.state_dict`) restores to the same next batch in a new process
(:meth:`EpisodeBatches.from_state`). The store's sequences are taken in the order of (tag, episode id),
not the order in which they were added (which parallel collection leaves to chance).

A batch (``T`` the longest piece's steps; the first seven keys are those of the model's ``StartInputs``):

==================  ===================  =======  ==========================================================
key                 shape                dtype    what
==================  ===================  =======  ==========================================================
``rgb``             (B, T, 3, H, W)      uint8    colour frames, channels first
``depth``           (B, T, 1, H, W)      float32  metres
``hint``            (B, T, 3, c, c)      uint8    the hint crop
``hint_box``        (B, T, 5)            float32  the box feature
``hint_visible``    (B, T)               bool
``prev_action``     (B, T)               int64    the action executed before each step
                                                  (4 at an episode's start)
``mask``            (B, T)               bool     real steps (context included); False on padding
``actions``         (B, T)               int64    the oracle's actions: the targets (0 on padding)
``alternatives``    (B, T)               int64    the oracle's second opinions (``actions`` where none)
``loss_mask``       (B, T)               bool     the steps whose loss counts (``mask`` without the context)
``weights``         (B, T)               float32  inflection weights on ``loss_mask``, 0 elsewhere
``episode_id``      (B,)                 int64
``first_step``      (B,)                 int64    the episode step of column 0
==================  ===================  =======  ==========================================================
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from signnav.errors import SignnavError
from signnav.models.policy import MIRRORED_ACTION
from signnav.training.store import FrameStore
from signnav.training.weighting import inflection_coefficient, inflection_weights

POOL_BATCHES = 16  # pieces are sorted by length within pools of about this many batches
CHANNELS_FIRST = (0, 3, 1, 2)  # (T, H, W, C) -> (T, C, H, W)


@dataclass(frozen=True)
class Piece:
    """Steps ``[start, end)`` of stored sequence ``entry``; the loss counts from ``loss_start``."""

    entry: int
    start: int
    loss_start: int
    end: int

    @property
    def length(self) -> int:
        return self.end - self.start


def cut_episode(entry: int, length: int, max_len: int, context: int = 0) -> list[Piece]:
    """The pieces of an episode of ``length`` steps: the first ``max_len`` steps, then pieces of up to
    ``max_len - context`` new steps, each after the ``context`` steps before it."""
    if not 0 <= context < max_len:
        raise ValueError(f"context must be in [0, max_len), got context {context}, max_len {max_len}")
    pieces = [Piece(entry, 0, 0, min(length, max_len))]
    while pieces[-1].end < length:
        begin = pieces[-1].end
        pieces.append(Piece(entry, begin - context, begin, min(length, begin + max_len - context)))
    return pieces


def epoch_plan(lengths: np.ndarray, batch_frames: int, seed: int, epoch: int) -> list[list[int]]:
    """The batches of one epoch, as lists of piece indices: pieces shuffled, sorted by length within pools
    of about ``POOL_BATCHES`` batches, cut into batches of at most ``batch_frames`` padded steps (or one
    piece), and the batches shuffled. A function of its arguments alone."""
    rng = np.random.default_rng([seed, epoch])
    order = rng.permutation(len(lengths))
    batches: list[list[int]] = []
    begin = 0
    while begin < len(order):
        end, frames = begin, 0
        while end < len(order) and frames < POOL_BATCHES * batch_frames:
            frames += int(lengths[order[end]])
            end += 1
        pool = order[begin:end]
        pool = pool[np.argsort(-lengths[pool], kind="stable")]
        current: list[int] = []
        for piece in pool:  # longest first, so the first piece of a batch sets its padded length
            if current and (len(current) + 1) * int(lengths[current[0]]) > batch_frames:
                batches.append(current)
                current = []
            current.append(int(piece))
        batches.append(current)
        begin = end
    return [batches[i] for i in rng.permutation(len(batches))]


class EpisodeBatches:
    """Batches of episode pieces from a store, epoch after epoch (see the module); use
    :func:`episode_batches` or :meth:`from_state`.

    Attributes:
        epoch, index: the position: the next batch is batch ``index`` of epoch ``epoch`` (with replicas,
            the next round starts there, and this replica's batch of it is ``index + rank``).
        coefficient: the inflection coefficient used.
        prefetch: load the next batch in a thread while this one is used (the same batches, in the same
            order; not part of the state).
        tag_limits: at most this many sequences of each tag named (e.g. ``{"expert": 800}``), a random
            subset drawn from ``seed``, the same in every epoch; tags not named are taken whole.
        episodes: only the sequences of these episode ids, of every tag (a run's ``train_episodes`` when
            the store holds more); None: all of them.
        mirror: the share of pieces, drawn afresh each epoch, taught as their mirror image (see the module);
            0: none.
        replica: (rank, world) of a DDP run: the batches go in rounds of ``world``, and this process loads
            and gives only batch ``rank`` of each whole round (a last, partial round of an epoch is left out,
            so that every replica makes the same number of updates); the position then advances by a round,
            the same in every replica. Not part of the state: a run may resume on another number of
            processes. (0, 1): every batch.
    """

    def __init__(
        self,
        store: FrameStore,
        batch_frames: int,
        max_len: int,
        seed: int,
        context: int = 0,
        coefficient: float | None = None,
        epochs: int | None = None,
        epoch: int = 0,
        index: int = 0,
        prefetch: bool = False,
        tag_limits: dict[str, int] | None = None,
        replica: tuple[int, int] = (0, 1),
        episodes: Iterable[int] | None = None,
        mirror: float = 0.0,
    ) -> None:
        if batch_frames < 1:
            raise ValueError(f"batch_frames must be >= 1, got {batch_frames}")
        if not 0.0 <= mirror <= 1.0:
            raise ValueError(f"mirror must be in [0, 1], got {mirror}")
        self.mirror = float(mirror)
        rank, world = (int(v) for v in replica)
        if not 0 <= rank < world:
            raise ValueError(f"replica must be (rank, world) with 0 <= rank < world, got {replica}")
        self.rank, self.world = rank, world
        if len(store) == 0:
            raise SignnavError(f"{store.folder}: the frame store is empty")
        self.store, self.batch_frames, self.max_len, self.context = store, batch_frames, max_len, context
        self.seed, self.epochs, self.epoch, self.index = int(seed), epochs, epoch, index
        self.coefficient = float(coefficient) if coefficient is not None else store_coefficient(store)
        self.tag_limits = {str(k): int(v) for k, v in (tag_limits or {}).items()}
        if any(v < 1 for v in self.tag_limits.values()):
            raise ValueError(f"tag_limits must be at least 1 sequence a tag, got {self.tag_limits}")
        self.episodes = None if episodes is None else sorted({int(e) for e in episodes})
        entries = sorted(store.entries, key=lambda e: (e.tag, e.episode_id))
        if self.episodes is not None:
            wanted = set(self.episodes)
            entries = [e for e in entries if e.episode_id in wanted]
            if not entries:
                raise SignnavError(f"{store.folder}: the store has none of the {len(wanted)} episodes given")
        entries = _limit_tags(entries, self.tag_limits, self.seed)
        self.pieces = [p for e in entries for p in cut_episode(e.index, e.length, max_len, context)]
        self._lengths = np.array([p.length for p in self.pieces])
        self._plan: tuple[int, list[list[int]]] | None = None
        self._flips: tuple[int, np.ndarray] | None = None
        self.prefetch = prefetch
        self._pool = None
        self._ahead = None
        for e in range(self.epoch, self.epochs if self.epochs is not None and world > 1 else self.epoch):
            self._whole_round(e)  # with a known end, too little data for the replicas fails here, up front

    def _whole_round(self, epoch: int) -> int:
        """Epoch ``epoch``'s batch count (each epoch packs its own shuffle, so the count varies a little);
        SignnavError if it cannot make one round of ``world`` batches, one a replica: a DDP run with this
        little data and this many replicas would make no update in that epoch without saying so."""
        count = len(self._epoch(epoch))
        if count < self.world:
            raise SignnavError(f"an epoch has {count} batches, fewer than the {self.world} replicas")
        return count

    @classmethod
    def from_state(
        cls,
        store: FrameStore,
        state: dict[str, Any],
        prefetch: bool = False,
        replica: tuple[int, int] = (0, 1),
    ) -> EpisodeBatches:
        """The iterator at the position ``state`` (:meth:`state_dict`) left off, over the same store."""
        if state.get("sequences") != len(store):
            raise SignnavError(
                f"the batch state is of a store of {state.get('sequences')} sequences, "
                f"this one has {len(store)}"
            )
        keys = ("batch_frames", "max_len", "seed", "context", "coefficient", "epochs", "epoch", "index")
        limits = state.get("tag_limits")  # (absent from states saved before tag limits existed)
        episodes = state.get("episodes")  # (absent from states saved before the episode filter: all)
        mirror = state.get("mirror", 0.0)  # (absent from states saved before mirroring: none)
        fields = {key: state[key] for key in keys}
        return cls(
            store,
            **fields,
            prefetch=prefetch,
            tag_limits=limits,
            replica=replica,
            episodes=episodes,
            mirror=mirror,
        )

    def state_dict(self) -> dict[str, Any]:
        """What restores this iterator to its next batch (JSON-able)."""
        return {
            "batch_frames": self.batch_frames,
            "max_len": self.max_len,
            "seed": self.seed,
            "context": self.context,
            "coefficient": self.coefficient,
            "epochs": self.epochs,
            "epoch": self.epoch,
            "index": self.index,
            "sequences": len(self.store),
            "tag_limits": self.tag_limits,
            "episodes": self.episodes,
            "mirror": self.mirror,
        }

    def batches_in_epoch(self, epoch: int) -> int:
        return len(self._epoch(epoch))

    def __iter__(self) -> EpisodeBatches:
        return self

    def __next__(self) -> dict[str, torch.Tensor]:
        position = self._position(self.epoch, self.index)
        if position is None:
            raise StopIteration
        self.epoch, self.index = position
        batch = self._take(self._mine(position))
        self.index += self.world
        if self.prefetch:
            ahead = self._position(self.epoch, self.index)
            self._read_ahead(None if ahead is None else self._mine(ahead))
        return batch

    def _mine(self, position: tuple[int, int]) -> tuple[int, int]:
        """This replica's batch of the round that starts at ``position``."""
        return position[0], position[1] + self.rank

    def _position(self, epoch: int, index: int) -> tuple[int, int] | None:
        """The (epoch, index) of the next whole round of ``world`` batches at or after this position (with
        one replica, the next batch); None past the last epoch."""
        while self.epochs is None or epoch < self.epochs:
            if index + self.world <= self._whole_round(epoch):
                return epoch, index
            epoch, index = epoch + 1, 0
        return None

    def _pieces_at(self, position: tuple[int, int]) -> list[Piece]:
        epoch, index = position
        return [self.pieces[i] for i in self._epoch(epoch)[index]]

    def _mirrored_at(self, position: tuple[int, int]) -> list[bool] | None:
        """Which pieces of the batch at ``position`` are mirrored (None: none), from the seed and epoch."""
        if self.mirror == 0.0:
            return None
        epoch, index = position
        if self._flips is None or self._flips[0] != epoch:
            rng = np.random.default_rng([self.seed, 31, epoch])
            self._flips = (epoch, rng.random(len(self.pieces)) < self.mirror)
        return [bool(self._flips[1][i]) for i in self._epoch(epoch)[index]]

    def _take(self, position: tuple[int, int]) -> dict[str, torch.Tensor]:
        ahead, self._ahead = self._ahead, None
        if ahead is not None and ahead[0] == position:
            return ahead[1].result()
        return self.load(self._pieces_at(position), self._mirrored_at(position))

    def _read_ahead(self, position: tuple[int, int] | None) -> None:
        """Start loading the batch at ``position`` in a thread, while the caller trains on this one (the
        shards' decompression releases the GIL). The position advances only when the batch is taken, so
        :meth:`state_dict` is never ahead of what was used."""
        if position is None:
            return
        if self._pool is None:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="signnav-batches")
        pieces = self._pieces_at(position)  # the plan is made here, in the caller's thread
        self._ahead = (position, self._pool.submit(self.load, pieces, self._mirrored_at(position)))

    def _epoch(self, epoch: int) -> list[list[int]]:
        if self._plan is None or self._plan[0] != epoch:
            self._plan = (epoch, epoch_plan(self._lengths, self.batch_frames, self.seed, epoch))
        return self._plan[1]

    def load(self, pieces: list[Piece], mirrored: list[bool] | None = None) -> dict[str, torch.Tensor]:
        """The batch of ``pieces`` (the module's table); those marked in ``mirrored`` as mirror images."""
        sim = self.store.sim
        h, w, c = sim.camera.height, sim.camera.width, sim.hints.crop_size
        b, t = len(pieces), max(p.length for p in pieces)
        out = {
            "rgb": np.zeros((b, t, 3, h, w), np.uint8),
            "depth": np.zeros((b, t, 1, h, w), np.float32),
            "hint": np.zeros((b, t, 3, c, c), np.uint8),
            "hint_box": np.zeros((b, t, 5), np.float32),
            "hint_visible": np.zeros((b, t), bool),
            "prev_action": np.zeros((b, t), np.int64),
            "mask": np.zeros((b, t), bool),
            "actions": np.zeros((b, t), np.int64),
            "alternatives": np.zeros((b, t), np.int64),
            "loss_mask": np.zeros((b, t), bool),
            "weights": np.zeros((b, t), np.float32),
            "episode_id": np.zeros(b, np.int64),
            "first_step": np.zeros(b, np.int64),
        }
        for i, piece in enumerate(pieces):
            sequence = self.store[piece.entry]
            steps, n = slice(piece.start, piece.end), piece.length
            for key in ("rgb", "depth", "hint"):
                out[key][i, :n] = getattr(sequence, key)[steps].transpose(CHANNELS_FIRST)
            out["hint_box"][i, :n] = sequence.hint_box[steps]
            out["hint_visible"][i, :n] = sequence.hint_visible[steps] > 0
            out["prev_action"][i, :n] = sequence.previous_actions[steps]
            out["mask"][i, :n] = True
            out["actions"][i, :n] = sequence.oracle_actions[steps]
            out["alternatives"][i, :n] = sequence.oracle_alternatives[steps]
            out["loss_mask"][i, piece.loss_start - piece.start : n] = True
            weights = inflection_weights(sequence.oracle_actions, self.coefficient)[steps]
            out["weights"][i, :n] = np.where(out["loss_mask"][i, :n], weights, 0.0)
            out["episode_id"][i], out["first_step"][i] = sequence.episode_id, piece.start
            if mirrored is not None and mirrored[i]:
                _mirror_row(out, i, n)
        return {key: torch.from_numpy(value) for key, value in out.items()}


def _mirror_row(batch: dict[str, np.ndarray], i: int, n: int) -> None:
    """Row ``i`` (its first ``n`` steps) of ``batch`` as the building's mirror image, in place: the images
    flipped about their vertical centre line, the visible hints' boxes with them (x0, x1 = 1 - x1, 1 - x0),
    LEFT and RIGHT swapped in the actions (the inflection weights stay: a swap keeps which steps change)."""
    for key in ("rgb", "depth", "hint"):
        batch[key][i, :n] = batch[key][i, :n, :, :, ::-1].copy()
    box, visible = batch["hint_box"][i, :n], batch["hint_visible"][i, :n]
    x0, x1 = box[:, 0].copy(), box[:, 2].copy()
    box[:, 0], box[:, 2] = np.where(visible, 1.0 - x1, x0), np.where(visible, 1.0 - x0, x1)
    for key in ("prev_action", "actions", "alternatives"):
        batch[key][i, :n] = MIRRORED_ACTION[batch[key][i, :n]]


def _limit_tags(entries: list, limits: dict[str, int], seed: int) -> list:
    """``entries`` (in their order) with at most ``limits[tag]`` of each named tag, drawn from ``seed``."""
    dropped: set[int] = set()
    for tag, limit in sorted(limits.items()):
        of_tag = np.array([i for i, e in enumerate(entries) if e.tag == tag], dtype=np.int64)
        if len(of_tag) > limit:
            rng = np.random.default_rng([seed, 29, len(of_tag)])
            kept = of_tag[rng.choice(len(of_tag), size=limit, replace=False)]
            dropped |= set(of_tag.tolist()) - set(kept.tolist())
    return [e for i, e in enumerate(entries) if i not in dropped]


def store_coefficient(store: FrameStore) -> float:
    """The inflection coefficient of everything in ``store`` (reads only the oracle's actions)."""
    return inflection_coefficient(store.oracle_actions(i) for i in range(len(store)))


def episode_batches(
    store: FrameStore,
    batch_frames: int,
    rng: np.random.Generator,
    max_len: int,
    context: int = 0,
    coefficient: float | None = None,
    epochs: int | None = None,
) -> EpisodeBatches:
    """Batches of whole episodes (pieces of at most ``max_len`` steps, ``context`` steps of context before
    each later piece) of about ``batch_frames`` steps, epoch after epoch (``epochs`` of them, or for ever),
    in an order drawn from ``rng``; ``coefficient`` None computes the inflection coefficient of the store."""
    seed = int(rng.integers(2**63))
    return EpisodeBatches(store, batch_frames, max_len, seed, context, coefficient, epochs)
