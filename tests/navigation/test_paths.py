"""Geodesic distance fields and reference paths: true distances, clear smooth paths at 0.25 m steps."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from scipy import interpolate
from shapely.geometry import LineString, box

from signnav.geometry import polyline_length
from signnav.navigation.graph import build_waypoint_graph
from signnav.navigation.grid import NavGridConfig, build_nav_grid
from signnav.navigation.paths import (
    PathPlanner,
    SmoothingConfig,
    _spline_points,
    even_steps,
    field_value,
    geodesic_field,
)
from signnav.scenes.floorplan import FloorPlan

SPACING = SmoothingConfig().spacing


def _planner(plan: FloorPlan, radius: float = 0.2) -> PathPlanner:
    grid = build_nav_grid(plan, NavGridConfig(agent_radius=radius))
    return PathPlanner(grid, build_waypoint_graph(grid, None, np.random.default_rng(0)))


@pytest.fixture(scope="module")
def planners(request) -> dict[str, PathPlanner]:
    names = ["plus_plan", "tee_plan", "ell_plan", "door_room_plan", "small_building_plan"]
    return {name: _planner(request.getfixturevalue(name)) for name in names}


def _random_pairs(planner: PathPlanner, count: int, seed: int, min_distance: float = 3.0):
    """``count`` (start, goal, geodesic distance) triples of random navigable cell centres."""
    grid = planner.grid
    cells = np.argwhere(grid.navigable)
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < count:
        start, goal = grid.to_world(cells[rng.integers(len(cells), size=2)])
        distance = float(field_value(grid, geodesic_field(grid, goal), start))
        if distance >= min_distance:
            pairs.append((start, goal, distance))
    return pairs


def _assert_reference_path(
    planner: PathPlanner, path: np.ndarray, start: np.ndarray, goal: np.ndarray
) -> None:
    assert path is not None
    assert path.ndim == 2 and path.shape[1] == 2
    np.testing.assert_allclose(path[0], start, atol=1e-9)
    np.testing.assert_allclose(path[-1], goal, atol=1e-9)
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    # Exactly the spacing, point to point, but for the last step, which ends at the goal.
    np.testing.assert_allclose(steps[:-1], SPACING, rtol=0.0, atol=1e-6)
    assert 0.0 < steps[-1] <= SPACING + 1e-6
    assert planner.path_clear(path)
    # Clearance along the path, between the points too (the grid sees walls to within a cell).
    dense = np.concatenate([np.linspace(a, b, 6) for a, b in zip(path[:-1], path[1:], strict=True)])
    assert planner.grid.clearance_at(dense).min() >= planner.grid.agent_radius - planner.grid.resolution


def test_even_steps_are_exactly_the_spacing_along_the_polyline() -> None:
    turn = np.linspace(0.0, 1.5 * math.pi, 400)
    spiral = np.column_stack([(2.0 + 0.3 * turn) * np.cos(turn), (2.0 + 0.3 * turn) * np.sin(turn)])
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.3], [-0.6, 1.3], [-0.6, 1.4]])
    for line in (spiral, corners):
        out = even_steps(line, 0.25)
        np.testing.assert_array_equal(out[0], line[0])
        np.testing.assert_array_equal(out[-1], line[-1])
        steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
        np.testing.assert_allclose(steps[:-1], 0.25, rtol=0.0, atol=1e-9)
        assert 0.0 < steps[-1] <= 0.25 + 1e-9
        # Every point lies on the polyline.
        assert shapely.distance(LineString(line), shapely.points(out)).max() < 1e-9
    np.testing.assert_array_equal(even_steps(np.array([[0.0, 0.0], [0.1, 0.0]]), 0.25), [[0, 0], [0.1, 0]])
    np.testing.assert_array_equal(even_steps(np.array([[2.0, 3.0], [2.0, 3.0]]), 0.25), [[2.0, 3.0]])
    exact = even_steps(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.25)  # the length a multiple of the spacing
    np.testing.assert_allclose(exact[:, 0], [0.0, 0.25, 0.5, 0.75, 1.0], atol=1e-12)
    with pytest.raises(ValueError, match="spacing"):
        even_steps(corners, 0.0)


def test_geodesic_field_is_the_straight_line_distance_in_an_open_room() -> None:
    plan = FloorPlan(name="open", kind="office", free_space=box(0, 0, 20, 10))
    grid = build_nav_grid(plan)
    goal = np.array([2.0, 3.0])
    field = geodesic_field(grid, goal)
    assert field.dtype == np.float32 and field.shape == grid.shape
    cells = np.argwhere(grid.navigable)
    xy = grid.to_world(cells)
    straight = np.linalg.norm(xy - goal, axis=1)
    value = field[cells[:, 0], cells[:, 1]]
    far = straight > 1.0
    assert np.all(np.abs(value[far] - straight[far]) <= 0.02 * straight[far])
    assert np.abs(value - straight).max() < 0.05  # near the goal too
    assert np.isinf(field[~grid.navigable]).all()


def test_geodesic_field_goes_round_the_inner_corner_of_an_l(ell_plan) -> None:
    grid = build_nav_grid(ell_plan)
    start, goal = np.array(ell_plan.place("East").position), np.array(ell_plan.place("North").position)
    inner_corner = np.array([2.4, 2.4])
    legs = np.linalg.norm(start - inner_corner) + np.linalg.norm(inner_corner - goal)
    distance = float(field_value(grid, geodesic_field(grid, goal), start))
    assert distance == pytest.approx(legs, rel=0.03)
    assert distance > 1.2 * np.linalg.norm(start - goal)  # not through the wall


def test_geodesic_field_is_inf_where_the_goal_cannot_be_reached() -> None:
    # Two rooms with no door: only the bigger one is navigable.
    plan = FloorPlan(
        name="two-rooms", kind="office", free_space=shapely.union_all([box(0, 0, 10, 6), box(10.2, 0, 14, 6)])
    )
    grid = build_nav_grid(plan)
    field = geodesic_field(grid, np.array([5.0, 3.0]))
    assert np.isfinite(field_value(grid, field, np.array([8.0, 1.0])))
    assert np.isinf(field_value(grid, field, np.array([12.0, 3.0])))  # the other room
    assert np.isinf(field_value(grid, field, np.array([10.1, 3.0])))  # in the wall
    assert np.isinf(field_value(grid, field, np.array([-50.0, 3.0])))  # off the grid
    planner = PathPlanner(grid, build_waypoint_graph(grid, None, np.random.default_rng(0)))
    assert planner.reference_path(np.array([12.0, 3.0]), np.array([5.0, 3.0])) is None


@pytest.mark.parametrize(
    "goal", [(1.2, 0.05), (-3.0, 1.2), (5.0, 5.0)], ids=["by-the-wall", "outside", "in-wall"]
)
def test_geodesic_field_refuses_a_goal_that_is_not_navigable(straight_plan, goal) -> None:
    grid = build_nav_grid(straight_plan)
    with pytest.raises(ValueError, match="not navigable"):
        geodesic_field(grid, np.array(goal))


@pytest.mark.parametrize("plan_name", ["plus_plan", "tee_plan", "ell_plan", "small_building_plan"])
def test_reference_paths_are_clear_evenly_spaced_and_about_as_long_as_the_geodesic(
    planners, plan_name
) -> None:
    planner = planners[plan_name]
    for start, goal, distance in _random_pairs(planner, 10, seed=11):
        path = planner.reference_path(start, goal)
        _assert_reference_path(planner, path, start, goal)
        # The path keeps a comfort margin from walls, so it may be a little longer; never much shorter.
        assert 0.97 * distance <= polyline_length(path) <= 1.15 * distance, (start, goal)


def test_a_straight_line_in_view_is_the_reference_path(planners) -> None:
    planner = planners["plus_plan"]
    start, goal = np.array([-8.0, 0.0]), np.array([8.0, 0.3])
    path = planner.reference_path(start, goal)
    _assert_reference_path(planner, path, start, goal)
    assert len(path) == math.ceil(np.linalg.norm(goal - start) / SPACING) + 1  # 64 steps and a short one
    direction = (goal - start) / np.linalg.norm(goal - start)
    off_line = np.abs((path - start) @ np.array([-direction[1], direction[0]]))
    assert off_line.max() < 1e-9


def test_the_path_into_the_room_goes_through_the_door(planners, door_room_plan) -> None:
    planner = planners["door_room_plan"]
    door = door_room_plan.doors[0]
    opening = box(
        door.position[0] - door.width / 2,
        door.position[1] - door.depth / 2,
        door.position[0] + door.width / 2,
        door.position[1] + door.depth / 2,
    )
    start, goal = (
        np.array(door_room_plan.place("West").position),
        np.array(door_room_plan.place("Room").position),
    )
    path = planner.reference_path(start, goal)
    _assert_reference_path(planner, path, start, goal)
    line = LineString(path)
    assert line.intersects(opening)
    assert line.difference(door_room_plan.free_space).length == pytest.approx(0.0, abs=1e-9)
    distance = float(field_value(planner.grid, geodesic_field(planner.grid, goal), start))
    assert polyline_length(path) <= 1.15 * distance


def test_paths_through_the_door_are_about_as_long_as_the_geodesic(planners, door_room_plan) -> None:
    planner = planners["door_room_plan"]
    grid = planner.grid
    door_y = door_room_plan.doors[0].position[1]
    cells = np.argwhere(grid.navigable)
    rng = np.random.default_rng(5)
    ratios = []
    while len(ratios) < 20:
        start, goal = grid.to_world(cells[rng.integers(len(cells), size=2)])
        distance = float(field_value(grid, geodesic_field(grid, goal), start))
        if (start[1] - door_y) * (goal[1] - door_y) < 0 and distance >= 3.0:  # one in the room, one not
            ratios.append(polyline_length(planner.reference_path(start, goal)) / distance)
    assert max(ratios) <= 1.15


@pytest.mark.parametrize("radius", [0.3, 0.45])
def test_smoothing_keeps_clearance_in_a_tight_door(door_room_plan, radius: float) -> None:
    planner = _planner(door_room_plan, radius)
    grid = planner.grid
    door_y = door_room_plan.doors[0].position[1]
    cells = np.argwhere(grid.navigable)
    room = cells[grid.to_world(cells)[:, 1] > door_y]
    corridor = cells[grid.to_world(cells)[:, 1] < door_y]
    rng = np.random.default_rng(2)
    for i in range(30):
        start = grid.to_world(room[rng.integers(len(room))])
        goal = grid.to_world(corridor[rng.integers(len(corridor))])
        if i % 2:
            start, goal = goal, start
        path = planner.reference_path(start, goal)
        _assert_reference_path(planner, path, start, goal)
        assert LineString(path).difference(door_room_plan.free_space).length == pytest.approx(0.0, abs=1e-9)


def test_graph_path_links_start_and_goal_through_the_graph(planners) -> None:
    planner = planners["ell_plan"]
    start, goal = np.array([11.0, 1.2]), np.array([1.2, 11.0])
    raw = planner.graph_path(start, goal)
    np.testing.assert_array_equal(raw[0], start)
    np.testing.assert_array_equal(raw[-1], goal)
    assert planner.path_clear(raw)
    inner = raw[1:-1]
    assert len(inner) >= 1
    # The inner points are graph nodes.
    assert planner.graph.tree.query(inner)[0].max() < 1e-9
    pulled = planner.string_pull(raw)
    assert len(pulled) <= len(raw) and planner.path_clear(pulled)
    assert polyline_length(pulled) <= polyline_length(raw) + 1e-9
    assert planner.reference_path(start, start).shape[0] == 1
    assert math.isfinite(polyline_length(planner.reference_path(start, goal)))


def _pulled_by_the_rule(planner: PathPlanner, path: np.ndarray) -> np.ndarray:
    """String-pulling as its docstring says, one batch of segment checks per kept waypoint."""
    grid, config = planner.grid, planner.config
    margins = (grid.agent_radius + config.comfort, grid.agent_radius + min(0.1, config.comfort))
    out, i = [path[0]], 0
    while i < len(path) - 1:
        step = 1
        for margin in margins:
            ok = grid.segments_clear(
                np.repeat(path[i][None], len(path) - i - 1, axis=0), path[i + 1 :], margin
            )
            if ok[1:].any():
                step = 1 + int(np.flatnonzero(ok)[-1])
                break
        i += step
        out.append(path[i])
    return np.array(out)


def test_string_pulling_keeps_the_farthest_waypoint_in_sight(planners) -> None:
    for name in ("small_building_plan", "door_room_plan"):
        planner = planners[name]
        for start, goal, _ in _random_pairs(planner, 15, seed=4):
            raw = planner.graph_path(start, goal)
            np.testing.assert_array_equal(planner.string_pull(raw), _pulled_by_the_rule(planner, raw))


def test_spline_points_are_fitpacks_to_the_bit() -> None:
    rng = np.random.default_rng(0)
    for count in (4, 9, 60, 400):
        points = np.cumsum(rng.normal(0.0, 0.25, (count, 2)), axis=0)
        for s in (0.0, 0.02 * count, 0.5 * count):
            tck, _ = interpolate.splprep([points[:, 0], points[:, 1]], s=s, k=3)
            u = np.linspace(0.0, 1.0, 8 * count)
            expected = np.column_stack(interpolate.splev(u, tck))
            knots, (cx, cy), degree = tck
            np.testing.assert_array_equal(_spline_points(knots, cx, cy, degree, u), expected)


@pytest.mark.parametrize("fields", [{"spacing": 0.0}, {"comfort": -1.0}, {"smoothing": -0.1}])
def test_smoothing_config_errors_name_the_field(fields: dict) -> None:
    (name,) = fields
    with pytest.raises(ValueError, match=f"SmoothingConfig.{name}"):
        SmoothingConfig(**fields)
