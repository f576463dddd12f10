"""Datasets: the LSI-Dataset build and its presets, datasets from a user's own scenes, ``dataset check``, and
the single-scene commands (``scenes generate``, ``scenes import-map``, ``scenes show``).

    from signnav.datasets import BuildConfig, build_dataset
    manifest = build_dataset(BuildConfig(preset="tiny", out="runs/tiny", seed=0))
"""

from signnav.datasets.build import BuildConfig, build_dataset
from signnav.datasets.manifest import read_manifest

__all__ = ["BuildConfig", "build_dataset", "read_manifest"]
