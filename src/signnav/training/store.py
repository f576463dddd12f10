"""Collected episode sequences on disk, so that a long training run collects once and every resumed piece
reuses them; loaded one episode at a time, so that a store larger than memory can be trained on.

    FOLDER/index.json            format, version, the dataset's manifest checksum, split, SimConfig, shards
    FOLDER/shards/NNNNN.npz      a shard: the sequences of one ``add`` chunk, each array its own member

A shard is a compressed ``.npz`` (deflate level 1, see :func:`_npz_bytes`) whose members are ``"{k}.{key}"``
for its k-th sequence and each of the sequence's arrays (:attr:`EpisodeSequence.arrays`), so that reading one
episode decompresses only its own members. Shards and then the index are written atomically
(:func:`signnav.fileio.atomic_write_bytes`): a store that was stopped while adding holds every shard its index
names, and adding again picks up from there (a half-written shard that the index does not name is written
over). One writer at a time. Shards written before the expert's second opinion was recorded (their index entry
has no ``"alternatives": true``) have no ``oracle_alternatives`` members; they read as the expert's action.

Each sequence is stored under a ``tag`` (``"expert"``, ``"dagger-1"``, ...): an episode appears at most
once per tag, so the aggregated data of DAgger's iterations can live in one store.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from signnav.errors import SignnavError
from signnav.fileio import atomic_write_bytes, read_json_object, sha256_file, write_json
from signnav.sim.agent import MotionConfig
from signnav.sim.camera import CameraConfig
from signnav.sim.hints import HintConfig
from signnav.sim.oracle import OracleConfig
from signnav.sim.simulator import SimConfig
from signnav.training.data import ACTION_KEYS, STORED_DTYPES, EpisodeSequence

STORE_FORMAT = "signnav-frames"
STORE_VERSION = 1
SHARD_EPISODES = 16
COMPRESS_LEVEL = 1
ARRAY_KEYS: tuple[str, ...] = (*STORED_DTYPES, *ACTION_KEYS)


@dataclass(frozen=True)
class StoreEntry:
    """Where one stored sequence is.

    Attributes:
        index: its position in the store (``store[index]``).
        tag: the collection it came from.
        episode_id, scene_id: the episode.
        length: its steps.
        shard: the shard's file name under ``shards/``.
        slot: its position in the shard.
    """

    index: int
    tag: str
    episode_id: int
    scene_id: str
    length: int
    shard: str
    slot: int


class FrameStore:
    """A folder of episode sequences of one split of one dataset, rendered with one SimConfig.

    Args:
        folder: the store's folder.
        data, split, sim: the dataset folder, its split and the simulated robot. Given, they create the store
            when the folder has none, and must match the one it has (SignnavError saying what differs).
            Left out, the folder must hold a store.
        shard_episodes: sequences per shard file when adding.
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        data: str | os.PathLike[str] | None = None,
        split: str | None = None,
        sim: SimConfig | None = None,
        shard_episodes: int = SHARD_EPISODES,
    ) -> None:
        if shard_episodes < 1:
            raise SignnavError(f"shard_episodes must be >= 1, got {shard_episodes}")
        self.folder = Path(folder)
        self.shard_episodes = shard_episodes
        given = (data is not None, split is not None, sim is not None)
        if any(given) and not all(given):
            raise SignnavError("give a FrameStore all of data, split and sim, or none of them")
        if self.index_path.is_file():
            self._index = _read_index(self.index_path)
            if data is not None:
                self._check_source(Path(data), str(split), sim)  # type: ignore[arg-type]
        elif data is not None:
            self._index = {
                "format": STORE_FORMAT,
                "version": STORE_VERSION,
                "data": str(Path(data)),
                "manifest_sha256": sha256_file(_manifest(Path(data))),
                "split": str(split),
                "sim": _sim_to_dict(sim),  # type: ignore[arg-type]
                "shards": [],
            }
            write_json(self.index_path, self._index)
        else:
            raise SignnavError(
                f"{self.folder}: no frame store here (no index.json); give data, split and sim"
            )
        self.sim = _sim_from_dict(self._index["sim"])
        self._entries = _entries(self._index["shards"])

    # ----- what is in it ----------------------------------------------------------------------------------

    @property
    def index_path(self) -> Path:
        return self.folder / "index.json"

    @property
    def split(self) -> str:
        return str(self._index["split"])

    @property
    def manifest_sha256(self) -> str:
        return str(self._index["manifest_sha256"])

    @property
    def entries(self) -> tuple[StoreEntry, ...]:
        return self._entries

    @property
    def frames(self) -> int:
        """Steps over all stored sequences."""
        return sum(e.length for e in self._entries)

    @property
    def tags(self) -> list[str]:
        """The tags in the store, in the order they were first added."""
        return list(dict.fromkeys(e.tag for e in self._entries))

    @property
    def alternatives_recorded(self) -> bool:
        """Whether every shard holds the expert's second opinion (``oracle_alternatives``); shards written
        before signnav recorded it read it as the expert's own action."""
        return all(shard.get("alternatives", False) for shard in self._index["shards"])

    def episode_ids(self, tag: str) -> set[int]:
        """The episodes stored under ``tag`` (what is left to collect after an interrupted ``add``)."""
        return {e.episode_id for e in self._entries if e.tag == tag}

    def __len__(self) -> int:
        return len(self._entries)

    def __getitem__(self, index: int) -> EpisodeSequence:
        """Stored sequence ``index``, read from its shard (only its own members)."""
        entry = self._entries[index]
        with self._open(entry.shard) as shard:
            members = set(shard.files)  # an older shard has no oracle_alternatives
            names = {key: f"{entry.slot}.{key}" for key in ARRAY_KEYS}
            arrays = {key: shard[name] for key, name in names.items() if name in members}
        return EpisodeSequence(entry.episode_id, entry.scene_id, **arrays)

    def __iter__(self) -> Iterator[EpisodeSequence]:
        for index in range(len(self)):
            yield self[index]

    def oracle_actions(self, index: int) -> np.ndarray:
        """(T,) the oracle's actions of stored sequence ``index``, read alone (small)."""
        entry = self._entries[index]
        with self._open(entry.shard) as shard:
            return shard[f"{entry.slot}.oracle_actions"]

    def action_arrays(self, index: int) -> dict[str, np.ndarray]:
        """The action arrays of stored sequence ``index`` (``ACTION_KEYS`` that its shard has: the oracle's,
        the executed and previous actions, the second opinions), read without its frames."""
        entry = self._entries[index]
        with self._open(entry.shard) as shard:
            members = set(shard.files)
            return {k: shard[f"{entry.slot}.{k}"] for k in ACTION_KEYS if f"{entry.slot}.{k}" in members}

    def describe(self) -> dict[str, Any]:
        """Sequences, frames, bytes on disk and per frame, and the raw bytes per frame of each array."""
        size = sum((self.folder / "shards" / s["file"]).stat().st_size for s in self._index["shards"])
        size += self.index_path.stat().st_size
        raw: dict[str, int] = {}
        if self._entries:
            first = self[0]
            raw = {key: int(value[0].nbytes) for key, value in first.arrays.items()}
        frames = self.frames
        return {
            "sequences": len(self),
            "frames": frames,
            "bytes": size,
            "bytes_per_frame": round(size / frames, 1) if frames else None,
            "raw_bytes_per_frame": raw,
            "raw_bytes_per_frame_total": sum(raw.values()),
            "tags": self.tags,
        }

    # ----- adding -----------------------------------------------------------------------------------------

    def add(self, sequences: Iterable[EpisodeSequence], tag: str = "expert") -> int:
        """Store ``sequences`` under ``tag``, a shard every ``shard_episodes`` as they come (so a stream of
        collected chunks needs little memory); returns how many were added. SignnavError for an episode
        already stored under ``tag``, or a sequence whose shapes do not match the store's SimConfig."""
        if not isinstance(tag, str) or not tag:
            raise SignnavError(f"a store tag is a non-empty string, got {tag!r}")
        seen = self.episode_ids(tag)
        pending: list[EpisodeSequence] = []
        added = 0
        for sequence in sequences:
            self._check_sequence(sequence)
            if sequence.episode_id in seen:
                raise SignnavError(f"episode {sequence.episode_id} is already in the store under tag {tag!r}")
            seen.add(sequence.episode_id)
            pending.append(sequence)
            if len(pending) == self.shard_episodes:
                added += self._write_shard(pending, tag)
                pending = []
        if pending:
            added += self._write_shard(pending, tag)
        return added

    def _write_shard(self, sequences: list[EpisodeSequence], tag: str) -> int:
        name = f"{len(self._index['shards']):05d}.npz"
        members = {f"{k}.{key}": value for k, s in enumerate(sequences) for key, value in s.arrays.items()}
        atomic_write_bytes(self.folder / "shards" / name, _npz_bytes(members))
        episodes = [[int(s.episode_id), s.scene_id, len(s)] for s in sequences]
        shard = {"file": name, "tag": tag, "episodes": episodes, "alternatives": True}
        self._index["shards"].append(shard)
        write_json(self.index_path, self._index)
        self._entries = _entries(self._index["shards"])
        return len(sequences)

    def _check_sequence(self, sequence: EpisodeSequence) -> None:
        cam, crop = self.sim.camera, self.sim.hints.crop_size
        shapes = {
            "rgb": (cam.height, cam.width, 3),
            "depth": (cam.height, cam.width, 1),
            "hint": (crop, crop, 3),
            "hint_box": (5,),
            "hint_visible": (),
        }
        for key, shape in shapes.items():
            value = getattr(sequence, key)
            if value.shape[1:] != shape or value.dtype != STORED_DTYPES[key]:
                raise SignnavError(
                    f"episode {sequence.episode_id}: {key} is {value.dtype} {value.shape[1:]}, "
                    f"the store holds {STORED_DTYPES[key]} {shape}"
                )

    def _check_source(self, data: Path, split: str, sim: SimConfig) -> None:
        checksum = sha256_file(_manifest(data))
        if checksum != self.manifest_sha256:
            raise SignnavError(
                f"{self.folder}: the store was collected from another dataset "
                f"(manifest {self.manifest_sha256[:12]}, {data} has {checksum[:12]}); use a new folder"
            )
        if split != self.split:
            raise SignnavError(f"{self.folder}: the store holds split {self.split!r}, not {split!r}")
        stored = _sim_to_dict(_sim_from_dict(self._index["sim"]))  # a field added since counts at its default
        if _sim_to_dict(sim) != stored:
            differ = _differences(stored, _sim_to_dict(sim))
            raise SignnavError(f"{self.folder}: the store was rendered with another SimConfig ({differ})")

    def _open(self, shard: str):
        path = self.folder / "shards" / shard
        try:
            return np.load(path, allow_pickle=False)
        except FileNotFoundError:
            raise SignnavError(f"{path}: a shard of the frame store is missing") from None


def _npz_bytes(members: dict[str, np.ndarray]) -> bytes:
    """An ``.npz`` (what ``np.load`` reads) compressed at deflate level 1: on 64 x 64 frames it writes about
    3.3 times as fast as ``np.savez_compressed``'s level 6 (5,500 against 1,700 frames per CPU second, faster
    than collection) for 20 % more bytes (5.5 against 4.6 kB a frame)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(
        buffer, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=COMPRESS_LEVEL
    ) as archive:
        for name, value in members.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.ascontiguousarray(value), allow_pickle=False)
    return buffer.getvalue()


def _entries(shards: list[dict[str, Any]]) -> tuple[StoreEntry, ...]:
    entries = []
    for shard in shards:
        for slot, (episode_id, scene_id, length) in enumerate(shard["episodes"]):
            entries.append(
                StoreEntry(len(entries), shard["tag"], episode_id, scene_id, length, shard["file"], slot)
            )
    return tuple(entries)


def _read_index(path: Path) -> dict[str, Any]:
    index = read_json_object(path, "frame store index")
    if index.get("format") != STORE_FORMAT:
        raise SignnavError(f"{path}: not a signnav frame store index")
    if index.get("version") != STORE_VERSION:
        raise SignnavError(
            f"{path}: frame store version {index.get('version')!r}, this signnav reads {STORE_VERSION}; "
            "collect again into a new folder"
        )
    return index


def _manifest(data: Path) -> Path:
    path = data / "manifest.json"
    if not path.is_file():
        raise SignnavError(f"{data}: not a signnav dataset (no manifest.json)")
    return path


def _sim_to_dict(sim: SimConfig) -> dict[str, Any]:
    if not isinstance(sim, SimConfig):
        raise SignnavError(f"sim must be a SimConfig, got {type(sim).__name__}")
    return json.loads(json.dumps(asdict(sim)))


def _sim_from_dict(fields: dict[str, Any]) -> SimConfig:
    parts = {"camera": CameraConfig, "motion": MotionConfig, "hints": HintConfig, "oracle": OracleConfig}
    nested = {name: kind(**fields[name]) for name, kind in parts.items()}
    rest = {k: v for k, v in fields.items() if k not in parts}
    return SimConfig(**nested, **rest)


def _differences(stored: dict[str, Any], given: dict[str, Any], prefix: str = "") -> str:
    found = []
    for key in sorted(set(stored) | set(given)):
        a, b = stored.get(key), given.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            inner = _differences(a, b, f"{prefix}{key}.")
            if inner:
                found.append(inner)
        elif a != b:
            found.append(f"{prefix}{key}: stored {a!r}, given {b!r}")
    return "; ".join(found)
