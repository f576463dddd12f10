"""The navigable grid: clearance from walls and obstacles, door passages, line of sight, segment checks."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

from signnav.navigation.grid import NavGridConfig, build_nav_grid
from signnav.scenes.floorplan import FloorPlan

RES = NavGridConfig().resolution


def _exact_clearance(plan: FloorPlan, xy: np.ndarray) -> np.ndarray:
    """Distance (m) from points to the nearest wall face or obstacle footprint, by shapely."""
    blocked = shapely.union_all([plan.free_space.boundary, *[o.polygon for o in plan.obstacles]])
    return shapely.distance(blocked, shapely.points(xy))


def _sample_cells(mask: np.ndarray, count: int, seed: int) -> np.ndarray:
    cells = np.argwhere(mask)
    rng = np.random.default_rng(seed)
    return cells[rng.choice(len(cells), size=min(count, len(cells)), replace=False)]


def _navigable_cells_keep_clear(plan: FloorPlan, radius: float) -> None:
    grid = build_nav_grid(plan, NavGridConfig(agent_radius=radius))
    # Every navigable cell, not a sample: the cells that break the rule sit in a few corners.
    xy = grid.to_world(np.argwhere(grid.navigable))
    assert shapely.contains_xy(plan.walkable(), xy[:, 0], xy[:, 1]).all()
    exact = _exact_clearance(plan, xy)
    worst = int(np.argmin(exact))
    assert exact[worst] >= radius - RES - 1e-6, (
        f"navigable cell at {xy[worst]} is {exact[worst]:.3f} m from a wall"
    )


@pytest.mark.parametrize("radius", [0.2, 0.35])
@pytest.mark.parametrize("plan_name", ["straight_plan", "ell_plan"])
def test_navigable_cells_keep_the_agent_radius_from_walls(request, plan_name: str, radius: float) -> None:
    _navigable_cells_keep_clear(request.getfixturevalue(plan_name), radius)


@pytest.mark.parametrize("plan_name", ["plus_plan", "small_building_plan"])
def test_navigable_cells_keep_the_agent_radius_at_south_west_corners(request, plan_name: str) -> None:
    _navigable_cells_keep_clear(request.getfixturevalue(plan_name), 0.2)


def test_clearance_layer_matches_the_exact_distance_in_the_open(small_building_plan) -> None:
    grid = build_nav_grid(small_building_plan)
    cells = _sample_cells(grid.navigable, 400, seed=3)
    xy = grid.to_world(cells)
    exact = _exact_clearance(small_building_plan, xy)
    clearance = grid.clearance[cells[:, 0], cells[:, 1]]
    # Away from corners the wall is found to within about a cell (the grid sees walls at cell edges).
    assert np.median(np.abs(clearance - exact)) <= RES
    np.testing.assert_allclose(grid.clearance_at(xy), clearance, atol=1e-5)


def test_floor_layer_holds_only_cells_whose_centres_are_on_the_floor() -> None:
    # Walls between cell edges, so that no cell centre lies on a wall.
    plan = FloorPlan(name="off-grid", kind="office", free_space=box(0.013, 0.013, 6.013, 4.013))
    grid = build_nav_grid(plan)
    xy = grid.to_world(np.argwhere(grid.floor))
    outside = ~shapely.contains_xy(plan.free_space, xy[:, 0], xy[:, 1])
    assert not outside.any(), f"{outside.sum()} floor cells outside the room, e.g. {xy[outside][0]}"


def test_a_bigger_agent_has_fewer_navigable_cells(plus_plan) -> None:
    counts = []
    previous = None
    for radius in (0.15, 0.2, 0.3, 0.5):
        grid = build_nav_grid(plus_plan, NavGridConfig(agent_radius=radius))
        counts.append(int(grid.navigable.sum()))
        if previous is not None:
            assert not (grid.navigable & ~previous).any(), (
                "a bigger agent may stand only where a smaller one can"
            )
        previous = grid.navigable
    assert all(a > b for a, b in zip(counts[:-1], counts[1:], strict=True))
    # Each 2.4 m corridor loses about 2 * the radius in width: 0.3 m more of radius is ~0.6 m of 2.4 m.
    assert counts[3] / counts[1] == pytest.approx((2.4 - 1.0) / (2.4 - 0.4), abs=0.05)


def test_a_one_metre_door_passes_a_small_agent_but_not_a_wide_one(door_room_plan) -> None:
    room = np.array(door_room_plan.place("Room").position)
    corridor = np.array(door_room_plan.place("West").position)
    door = np.array(door_room_plan.doors[0].position)
    small = build_nav_grid(door_room_plan, NavGridConfig(agent_radius=0.2))
    assert small.is_navigable(room) and small.is_navigable(corridor) and small.is_navigable(door)
    wide = build_nav_grid(door_room_plan, NavGridConfig(agent_radius=0.55))
    assert wide.is_navigable(corridor)
    assert not wide.is_navigable(door)
    # The room is wide enough itself, but not reachable: it drops out of the largest component.
    assert wide.clearance[tuple(wide.to_cell(room))] >= 0.55
    assert not wide.is_navigable(room)
    room_box = box(6, 2.6, 12, 7.6)
    room_cells = shapely.contains_xy(room_box, *wide.to_world(np.argwhere(wide.navigable)).T)
    assert not room_cells.any()


def test_an_agent_wider_than_the_door_does_not_pass(door_room_plan) -> None:
    grid = build_nav_grid(door_room_plan, NavGridConfig(agent_radius=0.52))
    assert grid.is_navigable(np.array(door_room_plan.place("West").position))
    assert not grid.is_navigable(np.array(door_room_plan.place("Room").position))


def test_obstacles_are_not_navigable(small_building_plan) -> None:
    grid = build_nav_grid(small_building_plan)
    xy = grid.to_world(np.argwhere(grid.navigable))
    for obstacle in small_building_plan.obstacles:
        inside = shapely.contains_xy(obstacle.polygon, xy[:, 0], xy[:, 1])
        assert not inside.any(), obstacle.kind
        assert not grid.is_navigable(np.array(obstacle.polygon.centroid.coords[0]))
        # The agent keeps its radius from the footprint too (within a cell).
        assert shapely.distance(obstacle.polygon, shapely.points(xy)).min() >= grid.agent_radius - RES
        centre = np.array(obstacle.polygon.centroid.coords[0])
        assert not grid.free[tuple(grid.to_cell(centre))]
        assert grid.floor[tuple(grid.to_cell(centre))]


def test_line_of_sight_is_blocked_by_walls_and_pillars_not_by_a_bench(small_building_plan) -> None:
    grid = build_nav_grid(small_building_plan)
    pillar = next(o for o in small_building_plan.obstacles if o.kind == "pillar")
    bench = next(o for o in small_building_plan.obstacles if o.kind == "bench")
    assert pillar.height >= 1.8 > bench.height

    def across(polygon, dx: float, dy: float) -> tuple[np.ndarray, np.ndarray]:
        c = np.array(polygon.centroid.coords[0])
        return c - (dx, dy), c + (dx, dy)

    cases = {
        "along the south corridor": ((3.0, 1.2), (11.0, 1.2), True),
        "across the loop's inner block": ((6.0, 1.2), (6.0, 13.2), False),
        "round the corner": ((1.2, 10.0), (10.0, 1.2), False),
        "from the corridor into the room, through the door": ((7.0, 13.0), (7.0, 17.0), True),
        "from the corridor into the room, through the wall": ((4.8, 13.0), (4.8, 17.0), False),
        "across the pillar": (*across(pillar.polygon, 1.5, 0.0), False),
        "across the bench": (*across(bench.polygon, 0.0, 1.0), True),
    }
    for name, (a, b, expected) in cases.items():
        assert bool(grid.line_of_sight(np.array(a), np.array(b))[0]) is expected, name
        assert bool(grid.line_of_sight(np.array(b), np.array(a))[0]) is expected, f"{name}, backwards"
    # Vectorised: (N, 2) inputs give (N,).
    starts = np.array([case[0] for case in cases.values()], dtype=np.float64)
    ends = np.array([case[1] for case in cases.values()], dtype=np.float64)
    np.testing.assert_array_equal(grid.line_of_sight(starts, ends), [case[2] for case in cases.values()])


def test_segments_are_clear_only_through_navigable_space(small_building_plan) -> None:
    grid = build_nav_grid(small_building_plan)
    assert grid.segment_clear(np.array([3.0, 1.2]), np.array([11.0, 1.2]))
    assert not grid.segment_clear(np.array([3.0, 1.2]), np.array([3.0, 13.2]))  # through the inner block
    # Grazing a wall closer than the agent radius is not clear, though the line is in free space.
    assert not grid.segment_clear(np.array([3.0, 0.1]), np.array([11.0, 0.1]))
    # A clearance asked for beyond the agent radius: the middle line of a 2.4 m corridor has 1.2 m.
    assert grid.segment_clear(np.array([3.0, 1.2]), np.array([11.0, 1.2]), min_clearance=1.0)
    assert not grid.segment_clear(np.array([3.0, 0.6]), np.array([11.0, 0.6]), min_clearance=1.0)
    a = np.array([[3.0, 1.2], [3.0, 1.2], [27.5, 1.0]])
    b = np.array([[11.0, 1.2], [3.0, 13.2], [30.5, 1.0]])  # the last one crosses the pillar
    np.testing.assert_array_equal(grid.segments_clear(a, b), [True, False, False])
    assert grid.segments_clear(np.zeros((0, 2)), np.zeros((0, 2))).shape == (0,)


def _cells_along(grid, a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Segment checks written out in numpy: every segment sampled at the same t, as many as
    the longest needs."""
    length = np.linalg.norm(b - a, axis=1)
    t = np.linspace(0.0, 1.0, max(2, int(np.ceil(length.max() / (0.5 * grid.resolution))) + 1))
    cols = np.floor((a[:, None, 0] + (b - a)[:, None, 0] * t - grid.origin[0]) / grid.resolution).astype(int)
    rows = np.floor((a[:, None, 1] + (b - a)[:, None, 1] * t - grid.origin[1]) / grid.resolution).astype(int)
    inside = (rows >= 0) & (rows < mask.shape[0]) & (cols >= 0) & (cols < mask.shape[1])
    hit = mask[np.clip(rows, 0, mask.shape[0] - 1), np.clip(cols, 0, mask.shape[1] - 1)] & inside
    return hit.all(axis=1)


def test_segment_checks_agree_with_plain_sampling(small_building_plan) -> None:
    grid = build_nav_grid(small_building_plan)
    rng = np.random.default_rng(0)
    cells = np.argwhere(grid.navigable)
    for trial in range(300):
        n = int(rng.integers(1, 40))
        a = grid.to_world(cells[rng.integers(len(cells), size=n)])
        b = a + rng.normal(0.0, [0.2, 2.0, 10.0][trial % 3], (n, 2))
        for margin in (None, 0.5):
            mask = grid.navigable if margin is None else grid.navigable & (grid.clearance >= margin)
            expected = _cells_along(grid, a, b, mask)
            np.testing.assert_array_equal(grid.segments_clear(a, b, margin), expected)


def test_cells_and_world_points_row_zero_is_south(straight_plan) -> None:
    grid = build_nav_grid(straight_plan)
    x0, y0, _, _ = straight_plan.bounds
    assert grid.origin == pytest.approx((x0 - 0.5, y0 - 0.5))
    cell = grid.to_cell(np.array([1.01, 2.0]))
    np.testing.assert_array_equal(cell, [int((2.0 + 0.5) / RES), int((1.01 + 0.5) / RES)])
    north = grid.to_cell(np.array([1.01, 2.3]))
    assert north[0] > cell[0] and north[1] == cell[1]
    centres = grid.to_world(np.argwhere(grid.navigable))
    np.testing.assert_array_equal(grid.to_cell(centres), np.argwhere(grid.navigable))
    # Off the grid: not navigable, no clearance.
    assert not grid.is_navigable(np.array([-100.0, 0.0]))
    assert grid.clearance_at(np.array([-100.0, 0.0])) == 0.0
    assert grid.navigable_area_m2 == pytest.approx(grid.navigable.sum() * RES**2)
    assert Point(1.0, 1.2).within(straight_plan.free_space)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("agent_radius", 0.0),
        ("agent_radius", 1.5),
        ("resolution", 0.001),
        ("resolution", 0.5),
        ("padding", -1.0),
    ],
)
def test_config_errors_name_the_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"NavGridConfig.{field}"):
        NavGridConfig(**{field: value})
