"""Build and check a dataset: buildings with signs, their episodes, a manifest with checksums.

Layout of a dataset folder ``DIR``::

    DIR/manifest.json                    written last: a folder without it is an unfinished build
    DIR/scenes/{scene_id}.glb, .json     the 3-D scene and its semantics
    DIR/episodes/{split}.json.gz         {"episodes": [...]}, VLN-CE-like
    DIR/pictures/{scene_id}.png          top-down pictures, for people

A build keeps its progress in ``DIR/.build/``: one file per finished building. A build that is stopped part
way resumes from there when run again with the same preset and seed; the manifest is only written once
every building is done, and ``.build/`` is then removed.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from signnav import __version__
from signnav.episodes.format import (
    SPLITS,
    Episode,
    atomic_write_bytes,
    episodes_path,
    write_episodes,
)
from signnav.episodes.presets import DatasetPreset, SceneSpec, get_preset
from signnav.episodes.sampling import EpisodeSampler
from signnav.errors import SignnavError

DATASET_FORMAT = "signnav-dataset"
DATASET_VERSION = 1
BUILD_DIR = ".build"


@dataclass(frozen=True)
class BuildOptions:
    """How a dataset is built: preset, seed, output folder, and how."""

    preset: str
    out: Path
    seed: int = 0
    overwrite: bool = False
    workers: int = 1
    pictures: bool = True
    labels: bool = False
    progress: bool = True


def build_dataset(options: BuildOptions) -> dict[str, Any]:
    """Build the dataset of ``options.preset`` into ``options.out``; returns the manifest."""
    preset = get_preset(options.preset)
    out = Path(options.out)
    state = {
        "format": DATASET_FORMAT,
        "preset": preset.name,
        "seed": int(options.seed),
        "version": DATASET_VERSION,
        "labels": bool(options.labels),
    }
    _prepare_folder(out, state, options.overwrite)
    specs = preset.scenes(options.seed)
    todo = [s for s in specs if not _scene_done(out, s)]
    started = time.perf_counter()
    _run_scenes(preset, options, todo)
    manifest = _finish(out, preset, options, specs, time.perf_counter() - started)
    return manifest


def _prepare_folder(out: Path, state: dict[str, Any], overwrite: bool) -> None:
    """Make ``out`` ready: new, or an unfinished build of the same recipe (resumed), or emptied if asked."""
    build = out / BUILD_DIR / "state.json"
    if out.exists() and not out.is_dir():
        raise SignnavError(f"{out} exists and is not a folder")
    if out.exists() and any(out.iterdir()):
        resumable = build.exists() and _read_json(build) == state and not (out / "manifest.json").exists()
        if overwrite:
            shutil.rmtree(out)
        elif not resumable:
            what = "a finished dataset" if (out / "manifest.json").exists() else "other files"
            raise SignnavError(f"{out} already holds {what}; choose another --out or pass --overwrite")
    (out / BUILD_DIR).mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(build, json.dumps(state, sort_keys=True).encode())


def _scene_done(out: Path, spec: SceneSpec) -> bool:
    record = out / BUILD_DIR / f"{spec.scene_id}.json"
    if not record.exists():
        return False
    try:
        data = _read_json(record)
        return all(sha256_file(out / name) == digest for name, digest in data["files"].items())
    except (OSError, KeyError, ValueError):
        return False


def _run_scenes(preset: DatasetPreset, options: BuildOptions, todo: list[SceneSpec]) -> None:
    from tqdm import tqdm

    jobs = [
        (preset.name, str(options.out), int(options.seed), spec, options.pictures, options.labels)
        for spec in todo
    ]
    bar = tqdm(total=len(jobs), desc="buildings", unit="scene", disable=not options.progress or not jobs)
    if options.workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            build_scene_job(job)
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=options.workers, mp_context=get_context("spawn")) as pool:
            for _ in pool.map(build_scene_job, jobs):
                bar.update()
    bar.close()


def build_scene_job(job: tuple[str, str, int, SceneSpec, bool, bool]) -> str:
    """Build one building of a dataset, its episodes and picture; record it in ``.build/``."""
    from signnav.scenes.io import save_scene
    from signnav.scenes.procedural import ProceduralConfig, generate_floor_plan
    from signnav.signage.coverage import CoverageReport, path_coverage
    from signnav.signage.placement import SignageConfig
    from signnav.signage.world import WorldConfig, build_world

    preset_name, out_str, seed, spec, pictures, labels = job
    preset, out = get_preset(preset_name), Path(out_str)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1, spec.index]))
    config = ProceduralConfig(
        kind=spec.kind,
        target_area_m2=spec.target_area_m2,
        name=spec.scene_id,
        area_per_place_m2=preset.area_per_place_m2,
        layout=preset.layout(spec.index),
    )
    plan = generate_floor_plan(config, rng).as_saved()
    config = WorldConfig(signage=SignageConfig(labels=labels))
    world = build_world(plan, config, graph_seed=int(rng.integers(2**31)))
    glb, semantics = save_scene(world.scene, out / "scenes", labels=labels)
    sampler = EpisodeSampler(spec.scene_id, plan.places, world.grid, world.planner)
    episodes: dict[str, list[dict]] = {}
    coverage = CoverageReport()
    used: set = set()
    seen_scenes = len(preset.kinds) - preset.unseen_scenes
    drawn_coverage = CoverageReport()
    redrawn = [0]

    def signed(episode) -> bool:
        # Every drawn episode is measured; one whose reference path the signs do not guide is drawn again, so
        # that a procedural dataset's episodes can all be done by following its signs.
        report = path_coverage(world.scene, world.grid, episode.reference_path, episode.goal.place)
        drawn_coverage.add(report)
        if report.covered == report.choices:
            coverage.add(report)
            return True
        redrawn[0] += 1
        return False

    for split in spec.splits:
        position = spec.index if split != "val_unseen" else spec.index - seen_scenes
        count = preset.episodes_per_scene(
            split, seen_scenes if split != "val_unseen" else preset.unseen_scenes
        )[position]
        split_rng = np.random.default_rng(np.random.SeedSequence([seed, 2, spec.index, SPLITS.index(split)]))
        if not preset.distance_bins:
            drawn = sampler.sample(count, preset.sampling, split_rng, used, accept=signed)
        else:  # long horizons: the split's episodes spread over the distance bins, each tagged with its bin
            drawn = []
            bins = preset.distance_bins
            for k, distance in enumerate(bins):
                share = count // len(bins) + (1 if k < count % len(bins) else 0)
                batch = sampler.sample(
                    share, preset.sampling_for_bin(distance), split_rng, used, accept=signed
                )
                drawn += [replace(e, info={**e.info, "distance_bin": distance}) for e in batch]
        episodes[split] = [e.to_dict() for e in drawn]
    files = {str(p.relative_to(out)): sha256_file(p) for p in (glb, semantics)}
    if pictures:
        from signnav.viz.topdown import save_topdown

        sample = [Episode.from_dict(e) for e in next(iter(episodes.values()))[:6]]
        picture = save_topdown(world, out / "pictures" / f"{spec.scene_id}.png", episodes=sample)
        files[str(picture.relative_to(out))] = sha256_file(picture)
    record = {
        "scene": _scene_summary(spec, world),
        "episodes": episodes,
        "coverage": {
            "choices": coverage.choices,
            "covered": coverage.covered,
            "drawn_choices": drawn_coverage.choices,
            "drawn_covered": drawn_coverage.covered,
            "redrawn": redrawn[0],
            "failures": [{"scene_id": spec.scene_id, **f} for f in drawn_coverage.failures],
        },
        "files": files,
    }
    atomic_write_bytes(out / BUILD_DIR / f"{spec.scene_id}.json", json.dumps(record, sort_keys=True).encode())
    return spec.scene_id


def _scene_summary(spec: SceneSpec, world) -> dict[str, Any]:
    scene = world.scene
    return {
        "id": spec.scene_id,
        "kind": spec.kind,
        "split": "val_unseen" if spec.splits == ("val_unseen",) else "train+val_seen",
        "floor_area_m2": round(scene.plan.floor_area_m2, 1),
        "navigable_area_m2": round(world.grid.navigable_area_m2, 1),
        "decision_points": len(scene.decision_points),
        "sign_faces": len(scene.sign_faces),
        "places": len(scene.plan.places),
    }


def _finish(out: Path, preset: DatasetPreset, options: BuildOptions, specs: list[SceneSpec], seconds: float):
    records = [_read_json(out / BUILD_DIR / f"{s.scene_id}.json") for s in specs]
    counts, lengths = {}, []
    for split in SPLITS:
        episodes = [Episode.from_dict(e) for r in records for e in r["episodes"].get(split, [])]
        episodes = [_renumber(e, i) for i, e in enumerate(episodes)]
        write_episodes(episodes_path(out, split), episodes)
        counts[split] = len(episodes)
        lengths.extend(e.reference_length_m for e in episodes)
    choices = sum(r["coverage"]["choices"] for r in records)
    covered = sum(r["coverage"]["covered"] for r in records)
    drawn_choices = sum(r["coverage"]["drawn_choices"] for r in records)
    drawn_covered = sum(r["coverage"]["drawn_covered"] for r in records)
    files: dict[str, str] = {}
    for r in records:
        files.update(r["files"])
    for split in SPLITS:
        files[str(episodes_path(out, split).relative_to(out))] = sha256_file(episodes_path(out, split))
    scenes = [r["scene"] for r in records]
    manifest = {
        "format": DATASET_FORMAT,
        "version": DATASET_VERSION,
        "signnav_version": __version__,
        "preset": preset.name,
        "seed": int(options.seed),
        "labels": bool(options.labels),
        "scenes": scenes,
        "episodes": counts,
        "mean_reference_length_m": round(float(np.mean(lengths)), 3) if lengths else 0.0,
        "mean_floor_area_m2": round(float(np.mean([s["floor_area_m2"] for s in scenes])), 1),
        "mean_navigable_area_m2": round(float(np.mean([s["navigable_area_m2"] for s in scenes])), 1),
        "signage_coverage": round(covered / choices, 5) if choices else 1.0,
        "signage_choices": choices,
        # Over every episode drawn, before those the signs do not guide were drawn again:
        "signage_coverage_drawn": round(drawn_covered / drawn_choices, 5) if drawn_choices else 1.0,
        "signage_choices_drawn": drawn_choices,
        "episodes_redrawn_for_signage": sum(r["coverage"]["redrawn"] for r in records),
        "coverage_failures": [f for r in records for f in r["coverage"]["failures"]][:20],
        "files": dict(sorted(files.items())),
    }
    atomic_write_bytes(out / "manifest.json", json.dumps(manifest, indent=1, sort_keys=True).encode())
    shutil.rmtree(out / BUILD_DIR, ignore_errors=True)
    return manifest


def _renumber(episode: Episode, index: int) -> Episode:
    return replace(episode, episode_id=index)


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _read_json(path: Path) -> Any:
    with open(path, encoding="utf-8") as f:
        return json.load(f)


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
    try:
        manifest = _read_json(path)
    except (OSError, ValueError) as exc:
        raise SignnavError(f"{path}: corrupt manifest ({exc.__class__.__name__})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != DATASET_FORMAT:
        raise SignnavError(f"{path}: not a signnav dataset manifest")
    if int(manifest.get("version", 0)) > DATASET_VERSION:
        raise SignnavError(
            f"{path}: dataset version {manifest['version']} is newer than this signnav; upgrade signnav"
        )
    return manifest
