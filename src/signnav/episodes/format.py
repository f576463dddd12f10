"""The episode file format: gzipped JSON close to VLN-CE's, ``{"episodes": [...]}``, one file per split.

Each episode holds at least ``episode_id``, ``scene_id``, ``start_position`` ([x, y, z], metres, world frame
z up), ``start_heading`` (radians, counter-clockwise from +x), ``goal`` (``place``, ``position``, ``radius``),
``reference_path`` (list of [x, y, z], points 0.25 m apart, to the millimetre the file keeps, but for a
shorter last step to the goal) and ``geodesic_distance`` (metres). The file also carries ``format`` and
``version`` so that old files fail with a message that says what to do.
"""

from __future__ import annotations

import gzip
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from signnav.errors import SignnavError
from signnav.fileio import atomic_write_bytes

T = TypeVar("T")

EPISODES_FORMAT = "signnav-episodes"
EPISODES_VERSION = 1
SPLITS: tuple[str, ...] = ("train", "val_seen", "val_unseen")


@dataclass(frozen=True)
class Goal:
    """Where an episode ends: a named place, its goal point [x, y, z] and the success radius (m)."""

    place: str
    position: tuple[float, float, float]
    radius: float = 1.0


@dataclass(frozen=True)
class Episode:
    """One navigation task: start pose, destination and the reference path to it."""

    episode_id: int
    scene_id: str
    start_position: tuple[float, float, float]
    start_heading: float
    goal: Goal
    reference_path: np.ndarray
    geodesic_distance: float
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def reference_length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.reference_path, axis=0), axis=1).sum())

    def to_dict(self) -> dict[str, Any]:
        return {
            "episode_id": self.episode_id,
            "scene_id": self.scene_id,
            "start_position": [round(float(v), 3) for v in self.start_position],
            "start_heading": round(float(self.start_heading), 4),
            "goal": {
                "place": self.goal.place,
                "position": [round(float(v), 3) for v in self.goal.position],
                "radius": self.goal.radius,
            },
            "reference_path": np.round(np.asarray(self.reference_path, dtype=np.float64), 3).tolist(),
            "geodesic_distance": round(float(self.geodesic_distance), 3),
            "info": self.info,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Episode:
        goal = data["goal"]
        path = np.asarray(data["reference_path"], dtype=np.float64)
        if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
            raise ValueError(
                f"reference_path must be a list of at least two [x, y, z] points, got shape {path.shape}"
            )
        return cls(
            episode_id=int(data["episode_id"]),
            scene_id=str(data["scene_id"]),
            start_position=tuple(float(v) for v in data["start_position"]),  # type: ignore[arg-type]
            start_heading=float(data["start_heading"]),
            goal=Goal(str(goal["place"]), tuple(float(v) for v in goal["position"]), float(goal["radius"])),  # type: ignore[arg-type]
            reference_path=path,
            geodesic_distance=float(data["geodesic_distance"]),
            info=dict(data.get("info", {})),
        )


def episodes_path(root: str | Path, split: str) -> Path:
    """``root/episodes/{split}.json.gz``; SignnavError naming the splits for an unknown one."""
    if split not in SPLITS:
        raise SignnavError(f"unknown split {split!r}; splits are {', '.join(SPLITS)}")
    return Path(root) / "episodes" / f"{split}.json.gz"


def write_episodes(path: str | Path, episodes: list[Episode], extra: dict[str, Any] | None = None) -> None:
    """Write episodes as gzipped JSON, atomically, with the same bytes for the same episodes."""
    payload = {"format": EPISODES_FORMAT, "version": EPISODES_VERSION, **(extra or {})}
    payload["episodes"] = [e.to_dict() for e in episodes]
    text = json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()
    buffer = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buffer, mtime=0, compresslevel=6) as gz:
        gz.write(text)
    atomic_write_bytes(Path(path), buffer.getvalue())


def read_episodes(path: str | Path) -> list[Episode]:
    """Read an episodes file; SignnavError naming the file if it is missing, corrupt or of another version."""
    path = Path(path)
    try:
        with gzip.open(path, "rt", encoding="utf-8") as f:
            payload = json.load(f)
    except FileNotFoundError:
        raise SignnavError(f"{path}: no such episodes file") from None
    except (OSError, EOFError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SignnavError(f"{path}: not a gzipped JSON episodes file ({exc.__class__.__name__})") from None
    if not isinstance(payload, dict) or "episodes" not in payload:
        raise SignnavError(f"{path}: no 'episodes' list in the file")
    if payload.get("format", EPISODES_FORMAT) != EPISODES_FORMAT:
        raise SignnavError(f"{path}: not a signnav episodes file (format {payload.get('format')!r})")
    version = payload.get("version", EPISODES_VERSION)
    if not isinstance(version, int):
        raise SignnavError(f"{path}: episodes format version must be an integer, got {version!r}")
    if version > EPISODES_VERSION:
        raise SignnavError(
            f"{path}: episodes format version {version} is newer than this signnav; upgrade signnav"
        )
    try:
        return [Episode.from_dict(e) for e in payload["episodes"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise SignnavError(f"{path}: malformed episode ({exc})") from None


def spread_evenly(items: Sequence[T], count: int, offset: int = 0) -> list[T]:
    """``count`` of ``items`` spread evenly over them, in order (all of them when ``count`` is not smaller).

    A split's episodes are grouped by scene, so a subset taken this way samples every scene. ``offset``
    shifts every pick that many items on: the subsets of offsets 0, 1, ... up to ``len(items) // count - 1``
    are disjoint, each spread as evenly (3,200 episodes give eight disjoint 400s), so a choice made on one
    can be checked on another that nobody chose on. Where one count divides another, the smaller subset is
    inside the larger of the same offset (the 400 of offset 0 are among the 1,600 of offset 0)."""
    n = min(count, len(items))
    room = len(items) // n if n else 0
    if not 0 <= offset < max(room, 1):
        raise ValueError(
            f"offset {offset} is out of range for {n} of {len(items)} items (0 to {max(room, 1) - 1})"
        )
    return [items[(i * len(items)) // n + offset] for i in range(n)]
