"""Arrow classes from the turn a path takes at a decision point, on hand-made paths through a junction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from signnav.geometry import resample_polyline
from signnav.signage.arrows import approach_of, arrow_class, entry_index, path_turn

# A junction at the origin with four branches, as the plus crossing has them: E, N, W, S.
CENTRE = np.zeros(2)
RADIUS = 2.0
APPROACHES = (0.0, math.pi / 2, math.pi, -math.pi / 2)
EAST, NORTH, WEST, SOUTH = range(4)


def _path(*corners: tuple[float, float]) -> np.ndarray:
    return resample_polyline(np.array(corners, dtype=np.float64), 0.25)


def _turn_from_west(path: np.ndarray) -> float:
    # A walker coming in by the west branch heads along approaches[WEST] + pi, i.e. east.
    return path_turn(path, CENTRE, RADIUS, APPROACHES[WEST] + math.pi)


@pytest.mark.parametrize(
    ("turn_deg", "arrow"),
    [
        (0.0, "straight"),
        (29.0, "straight"),
        (-29.0, "straight"),
        (31.0, "straight_left"),
        (45.0, "straight_left"),
        (-45.0, "straight_right"),
        (64.0, "straight_left"),
        (66.0, "left"),
        (90.0, "left"),
        (-90.0, "right"),
        (149.0, "left"),
        (-149.0, "right"),
        (151.0, "back"),
        (-151.0, "back"),
        (180.0, "back"),
        (-180.0, "back"),
        (360.0, "straight"),
    ],
)
def test_arrow_class_thresholds(turn_deg: float, arrow: str) -> None:
    assert arrow_class(math.radians(turn_deg)) == arrow


@pytest.mark.parametrize(
    ("turn_deg", "arrow"), [(270.0, "right"), (-270.0, "left"), (-315.0, "straight_left")]
)
def test_arrow_class_of_an_unwrapped_turn_is_that_of_the_same_direction(turn_deg: float, arrow: str) -> None:
    assert arrow_class(math.radians(turn_deg)) == arrow


def test_coming_from_the_west_and_going_north_is_a_left_turn() -> None:
    turn = _turn_from_west(_path((-8, 0), (0, 0), (0, 8)))
    assert turn == pytest.approx(math.pi / 2, abs=math.radians(10))
    assert arrow_class(turn) == "left"


@pytest.mark.parametrize(
    ("corners", "arrow"),
    [
        ([(-8, 0), (0, 0), (0, -8)], "right"),
        ([(-8, 0), (8, 0)], "straight"),
        ([(-8, 0), (0, 0), (8, 8)], "straight_left"),
        ([(-8, 0), (0, 0), (8, -8)], "straight_right"),
        # Into the junction and back out the way it came (a destination behind the walker).
        ([(-8, 0.6), (-0.5, 0.6), (-0.5, -0.6), (-8, -0.6)], "back"),
    ],
)
def test_turns_through_the_junction(corners, arrow: str) -> None:
    assert arrow_class(_turn_from_west(_path(*corners))) == arrow


def test_the_turn_is_read_where_the_path_leaves_the_area_not_at_its_end() -> None:
    # Left at the junction, then right again further on: the sign at the junction says left.
    path = _path((-8, 0), (0, 0), (0, 6), (8, 6))
    assert arrow_class(_turn_from_west(path)) == "left"


def test_a_destination_in_the_decision_area_or_before_it() -> None:
    # Ends at the centre: no turn to show.
    assert _turn_from_west(_path((-8, 0), (0.1, 0))) == 0.0
    # Ends just north of the centre, inside the area: the turn is towards the goal.
    assert arrow_class(_turn_from_west(_path((-8, 0), (0, 0), (0, 1.5)))) == "left"
    # Never reaches the area (the place is in a side room before the junction): the heading to the point
    # SET_OFF_M = 2 m along, here (-7.5, 1.5), 72 deg to the left.
    before = _path((-8, 0), (-7.5, 0), (-7.5, 4))
    assert entry_index(before, CENTRE, RADIUS) is None
    assert _turn_from_west(before) == pytest.approx(math.atan2(1.5, 0.5), abs=1e-6)
    assert arrow_class(_turn_from_west(before)) == "left"
    # Going back the way it came: back.
    assert arrow_class(_turn_from_west(_path((-8, 0), (-12, 0)))) == "back"


def test_entry_index_is_the_first_point_inside() -> None:
    path = _path((-8, 0), (8, 0))
    entry = entry_index(path, CENTRE, RADIUS)
    assert np.linalg.norm(path[entry]) <= RADIUS < np.linalg.norm(path[entry - 1])
    assert entry_index(path[len(path) // 2 :], CENTRE, RADIUS) == 0


@pytest.mark.parametrize(
    ("start", "branch"), [((-8, 0.5), WEST), ((8, -0.5), EAST), ((0.3, 8), NORTH), ((-0.3, -8), SOUTH)]
)
def test_approach_of_picks_the_branch_the_path_comes_by(start, branch: int) -> None:
    path = _path(start, (0, 0), (5, 5))
    entry = entry_index(path, CENTRE, RADIUS)
    assert approach_of(path, entry, CENTRE, APPROACHES, RADIUS) == branch


def test_approach_of_is_none_when_unclear() -> None:
    path = _path((-8, 0), (8, 0))
    # Starting inside: there is no point before the area.
    assert approach_of(path, 0, CENTRE, APPROACHES, RADIUS) is None
    # A corridor running east-west, a path coming in from the north-north-east, more than 60 deg off both.
    north = _path((2.5, 8), (0, 0), (-8, 0))
    entry = entry_index(north, CENTRE, RADIUS)
    assert approach_of(north, entry, CENTRE, (0.0, math.pi), RADIUS) is None
