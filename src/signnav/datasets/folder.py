"""The output folder of a build: new, an unfinished build of the same recipe (resumed), or replaced if asked.

Every refusal is one line naming the problem; nothing the user holds is touched unless ``overwrite`` is set,
and a symbolic link is never followed to be emptied.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from signnav.datasets.manifest import BUILD_DIR
from signnav.errors import SignnavError
from signnav.fileio import atomic_write_bytes, make_folder, read_json

STATE_FILE = "state.json"


def prepare_build_folder(out: Path, recipe: dict[str, Any], overwrite: bool) -> None:
    """Make ``out`` ready for a build of ``recipe`` and record the recipe in ``out/.build/state.json``."""
    if out.is_symlink():
        raise SignnavError(f"{out} is a symbolic link; give the folder it points to ({out.resolve()})")
    if out.exists() and not out.is_dir():
        raise SignnavError(f"{out} exists and is not a folder")
    if out.exists() and any(out.iterdir()):
        if overwrite:
            _empty(out)
        else:
            _check_resumable(out, recipe)
    make_folder(out / BUILD_DIR, "dataset folder")
    atomic_write_bytes(out / BUILD_DIR / STATE_FILE, json.dumps(recipe, sort_keys=True).encode())


def _check_resumable(out: Path, recipe: dict[str, Any]) -> None:
    if (out / "manifest.json").exists():
        raise SignnavError(f"{out} already holds a finished dataset; choose another folder or overwrite it")
    state_path = out / BUILD_DIR / STATE_FILE
    if not state_path.exists():
        raise SignnavError(f"{out} already holds other files; choose another folder or overwrite it")
    try:
        state = read_json(state_path, "build state file")
    except SignnavError:
        raise SignnavError(
            f"{state_path}: the unfinished build's state is corrupt; overwrite to start again"
        ) from None
    if state == recipe:
        return
    if not isinstance(state, dict):
        raise SignnavError(f"{state_path}: the unfinished build's state is corrupt; overwrite to start again")
    raise SignnavError(
        f"{out} holds an unfinished build of {_describe(state)}, not of {_describe(recipe)}; "
        "build that again to resume it, or overwrite"
    )


def _describe(recipe: dict[str, Any]) -> str:
    what = f"preset {recipe['preset']}" if recipe.get("preset") else f"{len(recipe.get('scenes', []))} scenes"
    words = [what, f"seed {recipe.get('seed')}"]
    if recipe.get("labels"):
        words.append("with labels")
    return ", ".join(words)


def _empty(out: Path) -> None:
    try:
        shutil.rmtree(out)
    except OSError as error:
        raise SignnavError(f"{out}: cannot empty the folder to overwrite it ({error.strerror})") from None
