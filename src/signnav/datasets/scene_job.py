"""One building of a dataset, built in a worker process: floor plan, signs, episodes, picture, record."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from signnav.datasets.manifest import BUILD_DIR
from signnav.datasets.presets import SceneSpec, get_preset
from signnav.episodes.format import SPLITS, Episode
from signnav.episodes.sampling import EpisodeSampler
from signnav.fileio import sha256_file, write_json


class SceneJob(NamedTuple):
    """What a worker needs to build one building of a preset (picklable)."""

    preset: str
    out: str
    seed: int
    spec: SceneSpec
    pictures: bool
    labels: bool


def build_scene_job(job: SceneJob) -> str:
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
    write_json(out / BUILD_DIR / f"{spec.scene_id}.json", record, indent=None)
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
