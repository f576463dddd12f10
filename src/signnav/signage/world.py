"""From a floor plan to a signed scene with its navigation structures: the one call every builder makes."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from signnav.navigation.graph import GraphConfig, WaypointGraph, build_waypoint_graph
from signnav.navigation.grid import NavGrid, NavGridConfig, build_nav_grid
from signnav.navigation.paths import PathPlanner, SmoothingConfig
from signnav.scenes.floorplan import FloorPlan
from signnav.scenes.semantics import Scene
from signnav.signage.decision_points import DecisionPointConfig, find_decision_points
from signnav.signage.placement import SignageConfig, place_signs


@dataclass(frozen=True)
class WorldConfig:
    """Every knob between a floor plan and a signed scene, saved with each scene."""

    nav: NavGridConfig = field(default_factory=NavGridConfig)
    graph: GraphConfig = field(default_factory=GraphConfig)
    smoothing: SmoothingConfig = field(default_factory=SmoothingConfig)
    decision: DecisionPointConfig = field(default_factory=DecisionPointConfig)
    signage: SignageConfig = field(default_factory=SignageConfig)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> WorldConfig:
        return cls(
            nav=NavGridConfig(**data.get("nav", {})),
            graph=GraphConfig(**data.get("graph", {})),
            smoothing=SmoothingConfig(**data.get("smoothing", {})),
            decision=DecisionPointConfig(**data.get("decision", {})),
            signage=SignageConfig(**data.get("signage", {})),
        )


@dataclass
class World:
    """A scene and what navigating it needs: the navigable grid, the waypoint graph and a path planner."""

    scene: Scene
    grid: NavGrid
    graph: WaypointGraph
    planner: PathPlanner


def build_world(plan: FloorPlan, config: WorldConfig | None = None, graph_seed: int = 0) -> World:
    """Find the decision points of ``plan``, put up its signs, and return the signed scene
    with its navigation.

    ``graph_seed`` seeds the waypoint graph; it is stored in the scene so that :func:`load_world` rebuilds
    the same graph.
    """
    config = config or WorldConfig()
    grid, graph, planner = _navigation(plan, config, graph_seed)
    decision_points = find_decision_points(grid, config.decision)
    faces = place_signs(plan, grid, planner, decision_points, config.signage)
    scene = Scene(
        plan=plan,
        decision_points=decision_points,
        sign_faces=faces,
        agent_radius=config.nav.agent_radius,
        metadata={
            "graph_seed": int(graph_seed),
            "world_config": config.to_dict(),
            "navigable_area_m2": round(grid.navigable_area_m2, 2),
            "graph_nodes": int(len(graph.nodes)),
            "graph_edges": int(len(graph.edges)),
        },
    )
    return World(scene, grid, graph, planner)


def signs_have_labels(scene: Scene) -> bool:
    """Whether the scene's signs show place names beside the arrows (a fact of the scene, as it was built)."""
    return WorldConfig.from_dict(scene.metadata.get("world_config", {})).signage.labels


def load_world(scene: Scene) -> World:
    """Rebuild the navigation structures of a saved scene (the same grid and graph as when it was built)."""
    config = WorldConfig.from_dict(scene.metadata.get("world_config", {}))
    grid, graph, planner = _navigation(scene.plan, config, int(scene.metadata.get("graph_seed", 0)))
    return World(scene, grid, graph, planner)


def _navigation(
    plan: FloorPlan, config: WorldConfig, graph_seed: int
) -> tuple[NavGrid, WaypointGraph, PathPlanner]:
    grid = build_nav_grid(plan, config.nav)
    if not grid.navigable.any():
        raise ValueError(
            f"{plan.name}: no space is wide enough for an agent of radius {config.nav.agent_radius} m"
        )
    graph = build_waypoint_graph(grid, config.graph, np.random.default_rng(graph_seed))
    return grid, graph, PathPlanner(grid, graph, config.smoothing)
