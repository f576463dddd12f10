"""Build a dataset: buildings with signs, their episodes, a manifest with checksums (layout:
:mod:`.manifest`).

A build keeps its progress in ``DIR/.build/``: one file per finished building. A build that is stopped part
way resumes from there when run again with the same configuration; the manifest is only written once every
building is done, and ``.build/`` is then removed.
"""

from __future__ import annotations

import shutil
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from signnav import __version__
from signnav.datasets.folder import prepare_build_folder
from signnav.datasets.manifest import BUILD_DIR, DATASET_FORMAT, DATASET_VERSION
from signnav.datasets.presets import PRESETS, DatasetPreset, SceneSpec, get_preset
from signnav.datasets.scene_job import SceneJob, build_scene_job
from signnav.episodes.format import SPLITS, Episode, episodes_path, write_episodes
from signnav.errors import SignnavError
from signnav.fileio import atomic_write_bytes, read_json_object, sha256_file, write_json

MAX_SEED = 2**63 - 1


@dataclass(frozen=True)
class BuildConfig:
    """How a dataset is built.

    Attributes:
        preset: the recipe (see :data:`~signnav.datasets.presets.PRESETS`): lsi, tiny, long-horizon, bench.
        out: the dataset folder to write.
        seed: the same seed gives the same bytes.
        overwrite: replace whatever ``out`` holds (otherwise a folder holding anything but an unfinished
            build of this same configuration is refused).
        workers: processes building scenes in parallel.
        pictures: write top-down pictures.
        labels: signs show place names beside the arrows.
        progress: show a progress bar.
    """

    preset: str
    out: Path
    seed: int = 0
    overwrite: bool = False
    workers: int = 1
    pictures: bool = True
    labels: bool = False
    progress: bool = True

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise SignnavError(f"unknown preset {self.preset!r}; presets are {', '.join(sorted(PRESETS))}")
        check_seed(self.seed)
        if (
            isinstance(self.workers, bool)
            or not isinstance(self.workers, int)
            or not 1 <= self.workers <= 256
        ):
            raise SignnavError(f"workers must be an integer in [1, 256], got {self.workers!r}")
        object.__setattr__(self, "out", Path(self.out))

    def recipe(self) -> dict[str, Any]:
        """What must match for a build to resume an unfinished one in the same folder."""
        return {
            "format": DATASET_FORMAT,
            "preset": self.preset,
            "seed": int(self.seed),
            "version": DATASET_VERSION,
            "labels": bool(self.labels),
        }


def check_seed(seed: Any) -> int:
    """``seed`` if it is an integer in [0, 2**63 - 1]; SignnavError otherwise."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) <= MAX_SEED:
        raise SignnavError(f"seed must be an integer in [0, 2**63 - 1], got {seed!r}")
    return int(seed)


def build_dataset(config: BuildConfig) -> dict[str, Any]:
    """Build the dataset of ``config.preset`` into ``config.out``; returns the manifest."""
    preset = get_preset(config.preset)
    out = config.out
    prepare_build_folder(out, config.recipe(), config.overwrite)
    write_json(out / "config.json", _config_json(config))
    specs = preset.scenes(config.seed)
    todo = [s for s in specs if not _scene_done(out, s)]
    _run_scenes(preset, config, todo)
    return _finish(out, preset, config, specs)


def _config_json(config: BuildConfig) -> dict[str, Any]:
    """What made the data (not where or how fast: the same recipe gives the same bytes)."""
    return {**config.recipe(), "pictures": config.pictures, "signnav_version": __version__}


def _scene_done(out: Path, spec: SceneSpec) -> bool:
    record = out / BUILD_DIR / f"{spec.scene_id}.json"
    if not record.exists():
        return False
    try:
        data = read_json_object(record, "build record")
        return all(sha256_file(out / name) == digest for name, digest in data["files"].items())
    except (SignnavError, OSError, KeyError, TypeError, AttributeError):
        return False  # a damaged record: that building is built again


def _run_scenes(preset: DatasetPreset, config: BuildConfig, todo: list[SceneSpec]) -> None:
    jobs = [
        SceneJob(preset.name, str(config.out), int(config.seed), s, config.pictures, config.labels)
        for s in todo
    ]
    run_jobs(build_scene_job, jobs, config.workers, config.progress)


def run_jobs(fn, jobs: list, workers: int, progress: bool) -> None:
    """``fn(job)`` for every job (one building each): here, or over ``workers`` spawned processes."""
    from tqdm import tqdm

    bar = tqdm(total=len(jobs), desc="buildings", unit="scene", disable=not progress or not jobs)
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            fn(job)
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            for _ in pool.map(fn, jobs):
                bar.update()
    bar.close()


def _finish(out: Path, preset: DatasetPreset, config: BuildConfig, specs: list[SceneSpec]) -> dict[str, Any]:
    records = [read_json_object(out / BUILD_DIR / f"{s.scene_id}.json", "build record") for s in specs]
    manifest = assemble_manifest(
        out, records, {"preset": preset.name, "seed": int(config.seed)}, config.labels
    )
    return manifest


def assemble_manifest(
    out: Path, records: list[dict[str, Any]], recipe: dict[str, Any], labels: bool
) -> dict[str, Any]:
    """Write the splits' episode files (renumbered in order) and the manifest from the buildings' records;
    remove ``.build/``. Returns the manifest."""
    counts, lengths = {}, []
    for split in SPLITS:
        episodes = [Episode.from_dict(e) for r in records for e in r["episodes"].get(split, [])]
        episodes = [replace(e, episode_id=i) for i, e in enumerate(episodes)]
        write_episodes(episodes_path(out, split), episodes)
        counts[split] = len(episodes)
        lengths.extend(e.reference_length_m for e in episodes)
    coverage = {k: sum(r["coverage"][k] for r in records) for k in records[0]["coverage"] if k != "failures"}
    files: dict[str, str] = {}
    for r in records:
        files.update(r["files"])
    for split in SPLITS:
        files[str(episodes_path(out, split).relative_to(out))] = sha256_file(episodes_path(out, split))
    scenes = [r["scene"] for r in records]
    choices, drawn_choices = coverage["choices"], coverage["drawn_choices"]
    manifest = {
        "format": DATASET_FORMAT,
        "version": DATASET_VERSION,
        "signnav_version": __version__,
        **recipe,
        "labels": bool(labels),
        "scenes": scenes,
        "episodes": counts,
        "mean_reference_length_m": round(float(np.mean(lengths)), 3) if lengths else 0.0,
        "mean_floor_area_m2": round(float(np.mean([s["floor_area_m2"] for s in scenes])), 1),
        "mean_navigable_area_m2": round(float(np.mean([s["navigable_area_m2"] for s in scenes])), 1),
        "signage_coverage": round(coverage["covered"] / choices, 5) if choices else 1.0,
        "signage_choices": choices,
        # Over every episode drawn, before those the signs do not guide were drawn again:
        "signage_coverage_drawn": round(coverage["drawn_covered"] / drawn_choices, 5)
        if drawn_choices
        else 1.0,
        "signage_choices_drawn": drawn_choices,
        "episodes_redrawn_for_signage": coverage["redrawn"],
        "coverage_failures": [f for r in records for f in r["coverage"]["failures"]][:20],
        "files": dict(sorted(files.items())),
    }
    # No trailing newline and one-space indents: the manifest's bytes are part of what a seed reproduces.
    atomic_write_bytes(out / "manifest.json", _manifest_bytes(manifest))
    shutil.rmtree(out / BUILD_DIR, ignore_errors=True)
    return manifest


def _manifest_bytes(manifest: dict[str, Any]) -> bytes:
    import json

    return json.dumps(manifest, indent=1, sort_keys=True).encode()
