"""Decision points from the medial axis: one junction per crossing with one approach per
branch, corners, halls."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, box

from signnav.geometry import wrap_angle
from signnav.navigation.grid import build_nav_grid
from signnav.scenes.floorplan import FloorPlan
from signnav.signage.decision_points import DecisionPointConfig, find_decision_points

EAST, NORTH, WEST, SOUTH = 0.0, math.pi / 2, math.pi, -math.pi / 2


def _points(plan: FloorPlan):
    return find_decision_points(build_nav_grid(plan))


def _assert_approaches(approaches: tuple[float, ...], expected: list[float], tol_deg: float = 15.0) -> None:
    """Each expected heading has exactly one approach within ``tol_deg``, and there are no others."""
    assert len(approaches) == len(expected), [round(math.degrees(a)) for a in approaches]
    for heading in expected:
        gaps = [abs(math.degrees(wrap_angle(a - heading))) for a in approaches]
        assert sorted(gaps)[0] <= tol_deg, (
            math.degrees(heading),
            [round(math.degrees(a)) for a in approaches],
        )


def _bent_corridor(turn_deg: float) -> FloorPlan:
    """A 2.4 m corridor 10 m east, then 10 m on, turned ``turn_deg`` counter-clockwise."""
    turn = math.radians(turn_deg)
    line = LineString([(0, 0), (10, 0), (10 + 10 * math.cos(turn), 10 * math.sin(turn))])
    corridor = line.buffer(1.2, cap_style="flat", join_style="mitre")
    return FloorPlan(name=f"bend-{turn_deg:g}", kind="office", free_space=corridor)


def test_a_crossing_is_one_junction_with_four_approaches(plus_plan) -> None:
    (point,) = _points(plus_plan)
    assert point.kind == "junction" and point.has_choice
    assert np.linalg.norm(point.position) < 0.3
    _assert_approaches(point.approaches, [EAST, NORTH, WEST, SOUTH])
    # The decision area covers the crossing square, and not much of the arms.
    assert 1.2 <= point.radius <= 3.0
    assert point.index == 0


def test_a_t_is_one_junction_with_three_approaches(tee_plan) -> None:
    (point,) = _points(tee_plan)
    assert point.kind == "junction" and point.has_choice
    assert np.linalg.norm(point.position) < 0.5
    _assert_approaches(point.approaches, [EAST, WEST, SOUTH])


def test_an_l_is_one_corner_with_two_approaches_at_right_angles(ell_plan) -> None:
    (point,) = _points(ell_plan)
    assert point.kind == "corner" and not point.has_choice
    assert shapely.Point(point.position).within(box(0, 0, 2.4, 2.4))
    _assert_approaches(point.approaches, [EAST, NORTH])
    between = abs(math.degrees(wrap_angle(point.approaches[0] - point.approaches[1])))
    assert between == pytest.approx(90.0, abs=15.0)


def test_a_straight_corridor_has_no_decision_point(straight_plan) -> None:
    assert _points(straight_plan) == ()


def test_a_gentle_bend_is_no_corner_and_a_sharp_one_is() -> None:
    assert _points(_bent_corridor(30.0)) == ()
    (point,) = _points(_bent_corridor(100.0))
    assert point.kind == "corner"
    assert np.linalg.norm(np.array(point.position) - (10.0, 0.0)) < 1.5
    _assert_approaches(point.approaches, [WEST, math.radians(100.0)])


def test_a_door_off_a_corridor_is_a_junction(door_room_plan) -> None:
    (point,) = _points(door_room_plan)
    assert point.kind == "junction"
    door = np.array(door_room_plan.doors[0].position)
    # In the corridor in front of the door, its area reaching the door.
    assert abs(point.position[0] - door[0]) < 0.5
    assert 0.0 < point.position[1] < 2.4
    assert np.linalg.norm(np.array(point.position) - door) <= point.radius
    _assert_approaches(point.approaches, [EAST, WEST, NORTH])


def test_a_hall_with_three_ways_in_is_a_hall_entrance() -> None:
    free = shapely.union_all(
        [box(-5, -5, 5, 5), box(-15, -1.2, -5, 1.2), box(5, -1.2, 15, 1.2), box(-1.2, 5, 1.2, 15)]
    )
    (point,) = _points(FloorPlan(name="hall", kind="office", free_space=free))
    assert point.kind == "hall_entrance"
    assert np.linalg.norm(point.position) < 1.0
    _assert_approaches(point.approaches, [EAST, WEST, NORTH])
    assert point.radius >= 5.0  # the area spans the hall to where the corridors enter


def test_the_small_building_has_its_junctions_and_corners(small_building_plan) -> None:
    points = _points(small_building_plan)
    expected = {
        (1.2, 1.2): "corner",
        (1.2, 13.2): "corner",
        (6.0, 1.2): "junction",  # the stairs stub
        (7.0, 13.2): "junction",  # the door to room A
        (13.2, 1.2): "junction",
        (13.2, 13.2): "junction",
    }
    assert len(points) == len(expected)
    for where, kind in expected.items():
        near = [p for p in points if np.linalg.norm(np.array(p.position) - where) < 0.6]
        assert len(near) == 1 and near[0].kind == kind, (where, near)
    assert [p.index for p in points] == list(range(len(points)))
    assert [p.position for p in points] == sorted(p.position for p in points)
    for point in points:
        assert len(point.approaches) == (2 if point.kind == "corner" else 3)
        assert all(-math.pi <= a <= math.pi for a in point.approaches)


@pytest.mark.parametrize("fields", [{"skeleton_resolution": 0.0}, {"corner_turn_deg": -10.0}])
def test_decision_point_config_errors_name_the_field(fields: dict) -> None:
    (name,) = fields
    with pytest.raises(ValueError, match=f"DecisionPointConfig.{name}"):
        DecisionPointConfig(**fields)
