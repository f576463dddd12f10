"""The episode file format: round trip, same bytes for the same episodes, VLN-CE keys, clear errors."""

from __future__ import annotations

import gzip
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from signnav.episodes.format import (
    EPISODES_FORMAT,
    EPISODES_VERSION,
    SPLITS,
    Episode,
    Goal,
    episodes_path,
    read_episodes,
    spread_evenly,
    write_episodes,
)
from signnav.errors import SignnavError


def _episodes(count: int = 3, seed: int = 0) -> list[Episode]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        xy = np.cumsum(rng.uniform(-0.25, 0.25, size=(12, 2)), axis=0) + rng.uniform(0, 20, 2)
        path = np.column_stack([xy, np.zeros(len(xy))])
        out.append(
            Episode(
                episode_id=i,
                scene_id=f"office-{i % 2:03d}",
                start_position=tuple(path[0]),
                start_heading=float(rng.uniform(-math.pi, math.pi)),
                goal=Goal(f"Room {i}", tuple(path[-1]), 1.0),
                reference_path=path,
                geodesic_distance=float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) * 0.9,
                info={"reference_length_m": 1.234},
            )
        )
    return out


def _raw(path: Path) -> dict:
    with gzip.open(path, "rt", encoding="utf-8") as f:
        return json.load(f)


def _write_raw(path: Path, payload: object) -> None:
    with gzip.open(path, "wt", encoding="utf-8") as f:
        json.dump(payload, f)


def test_write_read_round_trip(tmp_path: Path) -> None:
    episodes = _episodes()
    path = tmp_path / "train.json.gz"
    write_episodes(path, episodes)
    loaded = read_episodes(path)
    assert [e.to_dict() for e in loaded] == [e.to_dict() for e in episodes]
    assert all(isinstance(e, Episode) and e.reference_path.shape == (12, 3) for e in loaded)
    # What is stored is rounded to the millimetre: the values themselves come back to within that.
    for before, after in zip(episodes, loaded, strict=True):
        np.testing.assert_allclose(after.reference_path, before.reference_path, atol=5e-4)
        assert after.start_heading == pytest.approx(before.start_heading, abs=5e-5)
        assert after.goal == Goal(before.goal.place, after.goal.position, before.goal.radius)
    # Writing what was read gives the same file.
    again = tmp_path / "again.json.gz"
    write_episodes(again, loaded)
    assert again.read_bytes() == path.read_bytes()


def test_the_same_episodes_give_the_same_bytes(tmp_path: Path) -> None:
    first, second = tmp_path / "a" / "val_seen.json.gz", tmp_path / "b" / "val_seen.json.gz"
    write_episodes(first, _episodes(seed=4))
    write_episodes(second, _episodes(seed=4))
    data = first.read_bytes()
    assert data == second.read_bytes()
    assert data[:2] == b"\x1f\x8b" and data[4:8] == b"\x00\x00\x00\x00"  # gzip, mtime 0
    write_episodes(second, _episodes(seed=5))
    assert second.read_bytes() != data
    # The atomic write leaves no temporary file behind.
    assert sorted(p.name for p in first.parent.iterdir()) == ["val_seen.json.gz"]


def test_the_raw_json_has_the_vln_ce_keys(tmp_path: Path) -> None:
    path = tmp_path / "train.json.gz"
    write_episodes(path, _episodes(), extra={"scenes": ["office-000", "office-001"]})
    raw = _raw(path)
    assert raw["format"] == EPISODES_FORMAT and raw["version"] == EPISODES_VERSION
    assert raw["scenes"] == ["office-000", "office-001"]
    assert len(raw["episodes"]) == 3
    for episode in raw["episodes"]:
        assert isinstance(episode["episode_id"], int)
        assert isinstance(episode["scene_id"], str)
        assert len(episode["start_position"]) == 3
        assert isinstance(episode["start_heading"], float)
        assert set(episode["goal"]) >= {"place", "position", "radius"}
        assert len(episode["goal"]["position"]) == 3 and episode["goal"]["radius"] == 1.0
        assert all(len(point) == 3 for point in episode["reference_path"])
        assert episode["reference_path"][0] == episode["start_position"]
        assert episode["reference_path"][-1] == episode["goal"]["position"]
        assert episode["geodesic_distance"] > 0


def test_a_missing_file_is_named(tmp_path: Path) -> None:
    path = tmp_path / "nope.json.gz"
    with pytest.raises(SignnavError, match="nope.json.gz"):
        read_episodes(path)


@pytest.mark.parametrize(
    "content",
    [
        b"this is not gzip at all",
        gzip.compress(b'{"episodes": [')[:-6],  # cut short
        gzip.compress(b"not json"),
        gzip.compress(b"\xff\xfe\x00 bad utf-8"),
    ],
    ids=["not-gzip", "truncated", "not-json", "not-utf8"],
)
def test_a_corrupt_file_is_named(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "corrupt.json.gz"
    path.write_bytes(content)
    with pytest.raises(SignnavError, match="corrupt.json.gz"):
        read_episodes(path)


@pytest.mark.parametrize(
    "payload",
    [
        [1, 2, 3],
        {"format": EPISODES_FORMAT, "version": 1},
        {"episodes": [{"episode_id": 0}]},
        {"episodes": 7},
    ],
    ids=["a-list", "no-episodes", "episode-without-keys", "episodes-not-a-list"],
)
def test_a_malformed_file_is_named(tmp_path: Path, payload: object) -> None:
    path = tmp_path / "odd.json.gz"
    _write_raw(path, payload)
    with pytest.raises(SignnavError, match="odd.json.gz"):
        read_episodes(path)


def test_a_newer_version_says_to_upgrade(tmp_path: Path) -> None:
    path = tmp_path / "future.json.gz"
    write_episodes(path, _episodes(1))
    raw = _raw(path)
    raw["version"] = EPISODES_VERSION + 1
    _write_raw(path, raw)
    with pytest.raises(SignnavError, match=r"future\.json\.gz.*version 2.*upgrade"):
        read_episodes(path)


def test_a_reference_path_of_2d_points_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "flat.json.gz"
    write_episodes(path, _episodes(1))
    raw = _raw(path)
    raw["episodes"][0]["reference_path"] = [[0.0, 0.0], [0.25, 0.0], [0.5, 0.0]]
    _write_raw(path, raw)
    with pytest.raises(SignnavError, match="flat.json.gz"):
        read_episodes(path)


def test_splits_have_paths_and_an_unknown_split_lists_them(tmp_path: Path) -> None:
    assert episodes_path(tmp_path, "val_unseen") == tmp_path / "episodes" / "val_unseen.json.gz"
    with pytest.raises(SignnavError) as error:
        episodes_path(tmp_path, "test")
    assert "'test'" in str(error.value)
    for split in SPLITS:
        assert split in str(error.value)


def test_episode_reference_length() -> None:
    path = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 5.0, 0.0]])
    assert replace(_episodes(1)[0], reference_path=path).reference_length_m == pytest.approx(6.0)


def test_offsets_of_a_spread_give_disjoint_subsets_that_each_sample_the_whole_list() -> None:
    items = list(range(3200))
    subsets = [spread_evenly(items, 400, offset) for offset in range(8)]
    assert all(len(s) == 400 for s in subsets)
    assert sorted(i for s in subsets for i in s) == items  # disjoint, and together all of them
    assert subsets[0] == spread_evenly(items, 400)  # offset 0 is the plain spread
    assert set(subsets[0]) <= set(spread_evenly(items, 1600))  # nested within one offset
    assert set(subsets[1]).isdisjoint(spread_evenly(items, 1600))  # offset 1's 400 are the other 1,600's
    uneven = list(range(10))
    picks = [spread_evenly(uneven, 3, offset) for offset in range(3)]
    assert all(len(set(p)) == 3 for p in picks) and len({i for p in picks for i in p}) == 9
    with pytest.raises(ValueError, match="offset 8 is out of range for 400 of 3200 items"):
        spread_evenly(items, 400, 8)
    with pytest.raises(ValueError, match="out of range"):
        spread_evenly(items, 3200, 1)  # all of them: no room to shift
