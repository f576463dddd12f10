"""The dataset folder's manifest: what a finished dataset is, and how to open one.

Layout of a dataset folder ``DIR``::

    DIR/manifest.json                    written last: a folder without it is an unfinished build
    DIR/config.json                      the build's configuration (what made it)
    DIR/scenes/{scene_id}.glb, .json     the 3-D scene and its semantics
    DIR/episodes/{split}.json.gz         {"episodes": [...]}, VLN-CE-like
    DIR/pictures/{scene_id}.png          top-down pictures, for people
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from signnav.errors import SignnavError
from signnav.fileio import read_json

DATASET_FORMAT = "signnav-dataset"
DATASET_VERSION = 1
BUILD_DIR = ".build"


def read_manifest(root: str | Path) -> dict[str, Any]:
    """The manifest of a finished dataset; SignnavError saying what the folder is otherwise."""
    root = Path(root)
    if not root.is_dir():
        raise SignnavError(f"{root}: no such dataset folder")
    path = root / "manifest.json"
    if not path.exists():
        if (root / BUILD_DIR).exists():
            raise SignnavError(
                f"{root}: an unfinished build (no manifest.json); run the build again to resume it"
            )
        raise SignnavError(f"{root}: not a signnav dataset (no manifest.json)")
    manifest = read_json(path, "dataset manifest")
    if not isinstance(manifest, dict) or manifest.get("format") != DATASET_FORMAT:
        raise SignnavError(f"{path}: not a signnav dataset manifest")
    version = manifest.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise SignnavError(f"{path}: bad dataset format version {version!r} (a positive integer expected)")
    if version > DATASET_VERSION:
        raise SignnavError(f"{path}: dataset version {version} is newer than this signnav; upgrade signnav")
    return manifest
