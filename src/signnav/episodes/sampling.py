"""Episode sampling: start poses and destinations whose reference paths have the lengths asked for."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from signnav.episodes.format import Episode, Goal
from signnav.geometry import polyline_length, to_xyz
from signnav.navigation.grid import NavGrid
from signnav.navigation.paths import PathPlanner, geodesic_field


@dataclass(frozen=True)
class EpisodeSamplingConfig:
    """How episodes are drawn.

    Attributes:
        min_geodesic: shortest geodesic distance from start to goal, metres.
        max_geodesic: longest, metres; the target distance is drawn uniformly between the two.
        goal_radius: success radius around the goal point, metres (the paper's 1 m).
        start_clearance: extra clearance (m) beyond the agent radius that a start must have.
        max_detour: a reference path longer than this times the geodesic distance is rejected.
    """

    min_geodesic: float = 4.0
    max_geodesic: float = 15.0
    goal_radius: float = 1.0
    start_clearance: float = 0.1
    max_detour: float = 1.4

    def __post_init__(self) -> None:
        if not 0.0 < self.min_geodesic <= self.max_geodesic:
            raise ValueError(
                f"EpisodeSamplingConfig needs 0 < min_geodesic <= max_geodesic, got {self.min_geodesic}, "
                f"{self.max_geodesic}"
            )
        if self.goal_radius <= 0:
            raise ValueError(f"EpisodeSamplingConfig.goal_radius must be positive, got {self.goal_radius}")


class EpisodeSampler:
    """Draws episodes in one scene; keeps one geodesic field per destination."""

    def __init__(self, scene_id: str, places, grid: NavGrid, planner: PathPlanner) -> None:
        self.scene_id = scene_id
        self.places = list(places)
        self.grid = grid
        self.planner = planner
        self._fields: dict[str, np.ndarray] = {}
        self._starts = np.argwhere(grid.navigable)

    def field(self, place) -> np.ndarray:
        if place.name not in self._fields:
            self._fields[place.name] = geodesic_field(self.grid, np.asarray(place.position))
        return self._fields[place.name]

    def sample(
        self,
        count: int,
        config: EpisodeSamplingConfig,
        rng: np.random.Generator,
        exclude: set | None = None,
        accept=None,
    ) -> list[Episode]:
        """``count`` episodes (episode_id 0..count-1, renumbered by the caller); ``exclude`` holds the
        (start cell, place) keys already used, and is updated. ``accept(episode) -> bool``, if given, refuses
        episodes (they are drawn again)."""
        exclude = exclude if exclude is not None else set()
        clear = self.grid.clearance[self._starts[:, 0], self._starts[:, 1]] >= (
            self.grid.agent_radius + config.start_clearance
        )
        starts = self._starts[clear]
        episodes: list[Episode] = []
        attempts = 0
        while len(episodes) < count:
            attempts += 1
            if attempts > 50 * count + 100:
                raise RuntimeError(
                    f"{self.scene_id}: could only draw {len(episodes)} of {count} episodes "
                    f"with geodesic distance {config.min_geodesic}-{config.max_geodesic} m; "
                    "the building may be too small"
                )
            episode = self._draw(starts, config, rng, exclude)
            if episode is not None and (accept is None or accept(episode)):
                episodes.append(episode)
        return episodes

    def _draw(self, starts, config, rng, exclude) -> Episode | None:
        place = self.places[int(rng.integers(len(self.places)))]
        field = self.field(place)
        target = rng.uniform(config.min_geodesic, config.max_geodesic)
        distance = field[starts[:, 0], starts[:, 1]]
        near = np.flatnonzero(
            (np.abs(distance - target) < 0.5)
            & (distance >= config.min_geodesic)
            & (distance <= config.max_geodesic)
        )
        if len(near) == 0:
            return None
        cell = starts[near[int(rng.integers(len(near)))]]
        per_metre = max(1, int(round(1.0 / self.grid.resolution)))
        key = (int(cell[0]) // per_metre, int(cell[1]) // per_metre, place.name)  # one start per 1 m square
        if key in exclude:
            return None
        start = self.grid.to_world(cell)
        goal = np.asarray(place.position, dtype=np.float64)
        path = self.planner.reference_path(start, goal)
        geodesic = float(field[cell[0], cell[1]])
        if path is None:
            return None
        path = np.round(path, 3)  # as the episode file stores it: the stored path must be the clear one
        if not self.planner.path_clear(path):
            return None
        if polyline_length(path) > config.max_detour * geodesic + 1.0:
            return None
        exclude.add(key)
        heading = float(rng.uniform(-math.pi, math.pi))
        return Episode(
            episode_id=0,
            scene_id=self.scene_id,
            start_position=tuple(float(v) for v in (*start, 0.0)),  # type: ignore[arg-type]
            start_heading=heading,
            goal=Goal(place.name, (float(goal[0]), float(goal[1]), 0.0), config.goal_radius),
            reference_path=to_xyz(path),
            geodesic_distance=geodesic,
            info={"reference_length_m": round(polyline_length(path), 3)},
        )
