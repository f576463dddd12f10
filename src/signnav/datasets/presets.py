"""Dataset presets: which buildings a dataset holds, how they split, and how many episodes each split has."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from signnav.episodes.sampling import EpisodeSamplingConfig
from signnav.errors import SignnavError


@dataclass(frozen=True)
class SceneSpec:
    """One building of a dataset: its id, kind, target floor area, and the splits it serves."""

    index: int
    scene_id: str
    kind: str
    target_area_m2: float
    splits: tuple[str, ...]


@dataclass(frozen=True)
class DatasetPreset:
    """A dataset recipe.

    Attributes:
        name: preset name.
        kinds: building kind of each scene, in order; the last ``unseen_scenes`` are val_unseen only.
        area_range_m2: target floor area of each building is drawn uniformly in this range.
        unseen_scenes: how many scenes are held out for val_unseen.
        episodes: episodes per split, spread evenly over that split's scenes.
        sampling: how start and goal are drawn.
        area_per_place_m2: walkable area per named place (fewer places in big buildings keep builds quick).
        distance_bins: if given, each scene's episodes are spread evenly over these reference lengths (m),
            each drawn within ``bin_tolerance`` of its bin, and tagged ``info["distance_bin"]`` (long
            horizons).
        bin_tolerance: relative half-width of a distance bin.
        layouts: the procedural layout of each scene ("auto": drawn).
    """

    name: str
    kinds: tuple[str, ...]
    area_range_m2: tuple[float, float]
    unseen_scenes: int
    episodes: dict[str, int]
    sampling: EpisodeSamplingConfig = field(default_factory=EpisodeSamplingConfig)
    area_per_place_m2: float = 62.0
    distance_bins: tuple[float, ...] = ()
    bin_tolerance: float = 0.1
    layouts: tuple[str, ...] = ()

    def layout(self, index: int) -> str:
        return self.layouts[index] if index < len(self.layouts) else "auto"

    def sampling_for_bin(self, distance: float) -> EpisodeSamplingConfig:
        """How episodes of the ``distance`` bin are drawn."""
        return replace(
            self.sampling,
            min_geodesic=distance * (1.0 - self.bin_tolerance),
            max_geodesic=distance * (1.0 + self.bin_tolerance),
        )

    def scenes(self, seed: int) -> list[SceneSpec]:
        """The buildings of this preset for ``seed``: the same seed gives the same list."""
        rng = np.random.default_rng(np.random.SeedSequence([seed, 7001]))
        areas = rng.uniform(*self.area_range_m2, size=len(self.kinds))
        seen = len(self.kinds) - self.unseen_scenes
        return [
            SceneSpec(
                index=i,
                scene_id=f"{kind}-{i:02d}",
                kind=kind,
                target_area_m2=float(round(areas[i], 1)),
                splits=("train", "val_seen") if i < seen else ("val_unseen",),
            )
            for i, kind in enumerate(self.kinds)
        ]

    def episodes_per_scene(self, split: str, scene_count: int) -> list[int]:
        """Episode counts of the scenes of a split, as even as possible, summing to ``episodes[split]``."""
        total = self.episodes[split]
        base, extra = divmod(total, scene_count)
        return [base + (1 if i < extra else 0) for i in range(scene_count)]


_H, _A, _O = "hospital", "airport", "office"

PRESETS: dict[str, DatasetPreset] = {
    # The paper's LSI-Dataset: 20 buildings of about 1,000 m2 or more, 16 seen and 4 unseen,
    # 8,000 / 3,200 / 800 episodes, reference paths of about 10 m on average.
    "lsi": DatasetPreset(
        name="lsi",
        kinds=(_H, _A, _O, _H, _O, _A, _H, _O, _A, _H, _O, _A, _H, _O, _A, _H, _H, _A, _O, _O),
        area_range_m2=(1050.0, 1650.0),
        unseen_scenes=4,
        episodes={"train": 8000, "val_seen": 3200, "val_unseen": 800},
    ),
    # The same pipeline at test size: three small buildings, one of each kind, one of them unseen.
    "tiny": DatasetPreset(
        name="tiny",
        kinds=(_H, _O, _A),
        area_range_m2=(320.0, 420.0),
        unseen_scenes=1,
        episodes={"train": 24, "val_seen": 10, "val_unseen": 8},
        sampling=EpisodeSamplingConfig(min_geodesic=3.0, max_geodesic=12.0),
    ),
    # Two lsi-sized buildings for `signnav bench sim`: a hospital (seen) and an airport (unseen).
    "bench": DatasetPreset(
        name="bench",
        kinds=(_H, _A),
        area_range_m2=(1300.0, 1500.0),
        unseen_scenes=1,
        episodes={"train": 20, "val_seen": 20, "val_unseen": 40},
    ),
    # The paper's long-horizon test (Table II): episodes of about 40, 80, 120, 160 and 200 m of reference path
    # in two val-seen and two val-unseen buildings large enough for 200 m routes (hospitals of about
    # 10,000 m2).
    "long-horizon": DatasetPreset(
        name="long-horizon",
        kinds=(_H, _H, _H, _H),
        area_range_m2=(9000.0, 10000.0),
        unseen_scenes=2,
        episodes={"train": 0, "val_seen": 50, "val_unseen": 50},
        sampling=EpisodeSamplingConfig(max_detour=1.25),
        area_per_place_m2=400.0,
        distance_bins=(40.0, 80.0, 120.0, 160.0, 200.0),
        layouts=("ladder", "ring", "ladder", "ring"),
    ),
}


def get_preset(name: str) -> DatasetPreset:
    """The preset called ``name``; SignnavError listing the presets otherwise."""
    if name not in PRESETS:
        raise SignnavError(f"unknown preset {name!r}; presets are {', '.join(sorted(PRESETS))}")
    return PRESETS[name]
