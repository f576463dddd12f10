"""Single-scene workflows behind ``signnav scenes ...``: generate, import a map, show."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from signnav.datasets.build import check_seed
from signnav.episodes.sampling import EpisodeSampler, EpisodeSamplingConfig
from signnav.errors import SignnavError
from signnav.scenes.floorplan import FloorPlan


def generate_scene(
    kind: str, area_m2: float, seed: int, out: Path, name: str = "", labels: bool = False
) -> dict[str, Any]:
    """Generate one procedural building with signs; write ``{name}.glb``, ``.json`` and ``.png`` into
    ``out``."""
    from signnav.scenes.procedural import ProceduralConfig, generate_floor_plan

    rng = np.random.default_rng(np.random.SeedSequence([check_seed(seed), 11]))
    try:
        config = ProceduralConfig(kind=kind, target_area_m2=area_m2, name=name or f"{kind}-s{seed}")
    except ValueError as exc:
        raise SignnavError(str(exc)) from None
    plan = generate_floor_plan(config, rng)
    return _sign_and_save(plan, out, rng, labels)


def import_map_scene(
    yaml_path: Path,
    out: Path,
    places: Path | None = None,
    agent_radius: float = 0.2,
    name: str = "",
    seed: int = 0,
    free_thresh: float | None = None,
    occupied_thresh: float | None = None,
    max_map_pixels: int | None = None,
    max_map_area_m2: float | None = None,
) -> dict[str, Any]:
    """Import a ROS map_server map as a signed scene; write it into ``out`` and report its signage coverage
    (measured over 200 sampled reference paths; on an imported map it is reported, not forced).

    ``max_map_pixels`` and ``max_map_area_m2`` bound the image and the box round its free space (None:
    :class:`~signnav.scenes.mapimport.MapImportConfig`'s defaults); a map over either is refused before
    anything is written."""
    from signnav.scenes.mapimport import MapImportConfig, import_map

    check_seed(seed)
    if not 0.05 <= agent_radius <= 1.0:
        raise SignnavError(f"the agent radius must be in [0.05, 1] m, got {agent_radius}")
    try:
        # Passages narrower than the robot are no use to it: the smallest kept is the larger of 0.6 m and
        # its diameter.
        passage = max(MapImportConfig.min_passage_m, 2.0 * agent_radius)
        bounds = {"max_map_pixels": max_map_pixels, "max_map_area_m2": max_map_area_m2}
        config = MapImportConfig(
            agent_radius=agent_radius,
            min_passage_m=passage,
            goal_clearance_m=max(MapImportConfig.goal_clearance_m, agent_radius),
            name=name,
            **{key: value for key, value in bounds.items() if value is not None},
        )
    except ValueError as exc:
        raise SignnavError(str(exc)) from None
    plan = import_map(yaml_path, config, places, free_thresh=free_thresh, occupied_thresh=occupied_thresh)
    if len(plan.places) < 2:
        where = f"the places file {places} names" if places is not None else "the map has"
        hint = "name at least 2" if places is not None else "give a places file"
        raise SignnavError(
            f"{yaml_path}: {where} {len(plan.places)} usable place(s); a scene needs 2 ({hint})"
        )
    rng = np.random.default_rng(np.random.SeedSequence([seed, 12]))
    return _sign_and_save(plan, out, rng, labels=False, agent_radius=agent_radius)


def show_scene(scene_path: Path, out: Path, paths: int = 6, seed: int = 0) -> dict[str, Any]:
    """Draw a saved scene from above with ``paths`` sample reference paths."""
    from signnav.scenes.io import load_scene
    from signnav.signage.world import load_world
    from signnav.viz.topdown import save_topdown

    if paths < 0:
        raise SignnavError(f"paths must be >= 0, got {paths}")
    world = load_world(load_scene(scene_path))
    episodes = _sample(world, paths, np.random.default_rng(check_seed(seed))) if paths else []
    save_topdown(world, out, episodes=episodes)
    return {"picture": str(out), "scene": world.scene.scene_id}


def _sign_and_save(
    plan: FloorPlan, out: Path, rng, labels: bool, agent_radius: float = 0.2
) -> dict[str, Any]:
    from signnav.navigation.grid import NavGridConfig
    from signnav.scenes.io import save_scene
    from signnav.signage.coverage import CoverageReport, path_coverage
    from signnav.signage.placement import SignageConfig
    from signnav.signage.world import WorldConfig, build_world
    from signnav.viz.topdown import save_topdown

    plan = plan.as_saved()
    config = WorldConfig(nav=NavGridConfig(agent_radius=agent_radius), signage=SignageConfig(labels=labels))
    try:
        world = build_world(plan, config, graph_seed=int(rng.integers(2**31)))
    except ValueError as exc:
        raise SignnavError(str(exc)) from None
    episodes = _sample(world, 200, rng)
    coverage = CoverageReport()
    for episode in episodes:
        coverage.add(path_coverage(world.scene, world.grid, episode.reference_path, episode.goal.place))
    glb, semantics = save_scene(world.scene, out, labels=labels)
    picture = save_topdown(world, Path(out) / f"{plan.name}.png", episodes=episodes[:6])
    return {
        "scene": plan.name,
        "kind": plan.kind,
        "floor_area_m2": round(plan.floor_area_m2, 1),
        "navigable_area_m2": round(world.grid.navigable_area_m2, 1),
        "places": len(plan.places),
        "decision_points": len(world.scene.decision_points),
        "sign_faces": len(world.scene.sign_faces),
        "signage_coverage": round(coverage.ratio, 4),
        "coverage_sample_paths": len(episodes),
        "files": [str(glb), str(semantics), str(picture)],
    }


def _sample(world, count: int, rng: np.random.Generator):
    sampler = EpisodeSampler(world.scene.scene_id, world.scene.plan.places, world.grid, world.planner)
    config = EpisodeSamplingConfig(min_geodesic=3.0, max_geodesic=20.0)
    try:
        return sampler.sample(count, config, rng)
    except RuntimeError:
        return sampler.sample(
            max(1, count // 10), EpisodeSamplingConfig(min_geodesic=1.0, max_geodesic=8.0), rng
        )
