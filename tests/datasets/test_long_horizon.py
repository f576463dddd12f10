"""Distance-binned presets (the long-horizon test): every episode is tagged with its bin and lies in it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from signnav.datasets import BuildConfig, build_dataset, presets
from signnav.episodes.format import episodes_path, read_episodes


def test_binned_preset_tags_and_bounds_every_episode(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    binned = replace(
        presets.PRESETS["tiny"],
        name="tiny-bins",
        kinds=("office", "hospital"),
        unseen_scenes=1,
        episodes={"train": 0, "val_seen": 4, "val_unseen": 4},
        distance_bins=(5.0, 10.0),
        bin_tolerance=0.2,
    )
    monkeypatch.setitem(presets.PRESETS, "tiny-bins", binned)
    build_dataset(
        BuildConfig(preset="tiny-bins", out=tmp_path / "bins", seed=1, progress=False, pictures=False)
    )
    for split in ("val_seen", "val_unseen"):
        episodes = read_episodes(episodes_path(tmp_path / "bins", split))
        assert len(episodes) == 4
        assert sorted(e.info["distance_bin"] for e in episodes) == [5.0, 5.0, 10.0, 10.0]
        for e in episodes:
            b = e.info["distance_bin"]
            assert 0.8 * b <= e.geodesic_distance <= 1.2 * b
    assert read_episodes(episodes_path(tmp_path / "bins", "train")) == []
