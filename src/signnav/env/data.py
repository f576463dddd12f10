"""A dataset made by ``signnav dataset build``, opened for simulation: its episodes and a cache of its scenes.

Scenes load when an episode first needs them and stay in a small least-recently-used cache, so that an
environment over 20 buildings starts at once and holds only a few in memory.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from pathlib import Path

from signnav.datasets.manifest import read_manifest
from signnav.episodes.format import Episode, episodes_path, read_episodes
from signnav.errors import SignnavError
from signnav.sim.simulator import SceneAssets, SimConfig


class Dataset:
    """The episodes of a dataset folder and its scenes, loaded lazily.

    Args:
        root: the folder ``signnav dataset build --out`` wrote.
        max_scenes: how many scenes' assets to keep in memory at once.
    """

    def __init__(self, root: str | os.PathLike[str], max_scenes: int = 4) -> None:
        self.root = Path(root)
        self.manifest = read_manifest(self.root)
        if max_scenes < 1:
            raise ValueError(f"max_scenes must be >= 1, got {max_scenes}")
        self.max_scenes = max_scenes
        self._episodes: dict[str, list[Episode]] = {}
        self._assets: OrderedDict[tuple[str, SimConfig], SceneAssets] = OrderedDict()

    @property
    def scene_ids(self) -> list[str]:
        return [s["id"] for s in self.manifest.get("scenes", [])]

    def scene_kinds(self) -> dict[str, str]:
        """Each scene's kind of building (``hospital``, ``airport``, ``office``, ...) where the manifest
        names one (an imported scene may not)."""
        return {s["id"]: str(s["kind"]) for s in self.manifest.get("scenes", []) if s.get("kind")}

    def episodes(self, split: str) -> list[Episode]:
        """The episodes of ``split``; SignnavError for an unknown split or a missing file."""
        if split not in self._episodes:
            episodes = read_episodes(episodes_path(self.root, split))
            if not episodes:
                raise SignnavError(f"{self.root}: split {split!r} has no episodes")
            self._episodes[split] = episodes
        return self._episodes[split]

    def scene_path(self, scene_id: str) -> Path:
        return self.root / "scenes" / f"{scene_id}.json"

    def assets(self, scene_id: str, config: SimConfig) -> SceneAssets:
        """The simulation assets of a scene, loaded on first use and cached."""
        key = (scene_id, config)
        if key in self._assets:
            self._assets.move_to_end(key)
            return self._assets[key]
        path = self.scene_path(scene_id)
        if not path.is_file():
            raise SignnavError(f"{path}: scene {scene_id!r} of the dataset is missing")
        assets = SceneAssets.load(path, config)
        self._assets[key] = assets
        while len(self._assets) > self.max_scenes:
            self._assets.popitem(last=False)
        return assets

    def __len__(self) -> int:
        return len(self.scene_ids)
