"""Sign placement: one face per approach, turned to its walkers, the arrows the paths take, arrival marks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point

from signnav.geometry import heading_of, heading_vector, wrap_angle
from signnav.scenes.floorplan import FloorPlan, Place
from signnav.signage.arrows import arrow_class
from signnav.signage.placement import SignageConfig
from signnav.signage.world import World, WorldConfig, build_world

HEAD_HEIGHT = 1.8


def _decision_faces(world: World):
    return [f for f in world.scene.sign_faces if f.decision_point is not None]


def _arrival_faces(world: World):
    return [f for f in world.scene.sign_faces if f.decision_point is None]


def _angle_gap(a: float, b: float) -> float:
    return abs(float(wrap_angle(a - b)))


@pytest.fixture(scope="module", params=["plus_world", "small_building_world"])
def world(request) -> World:
    return request.getfixturevalue(request.param)


def test_each_approach_of_the_crossing_has_one_face(plus_world) -> None:
    (point,) = plus_world.scene.decision_points
    faces = _decision_faces(plus_world)
    assert sorted(f.approach for f in faces) == list(range(len(point.approaches))) == [0, 1, 2, 3]
    assert all(f.decision_point == point.index for f in faces)
    assert [f.index for f in plus_world.scene.sign_faces] == list(range(len(plus_world.scene.sign_faces)))


def test_the_face_turned_west_shows_each_place_its_way(plus_world) -> None:
    (point,) = plus_world.scene.decision_points
    (face,) = [
        f for f in _decision_faces(plus_world) if _angle_gap(f.normal_heading, math.pi) < math.radians(10)
    ]
    # It is read by walkers who come from the west heading east.
    assert _angle_gap(point.approaches[face.approach], math.pi) < math.radians(10)
    assert face.arrow_for("East") == "straight"
    assert face.arrow_for("North") == "left"
    assert face.arrow_for("South") == "right"
    assert face.arrow_for("West") == "back"
    assert face.arrow_for("Nowhere") is None
    # Rows are listed in the order real signs use.
    assert [r.arrow for r in face.rows] == ["straight", "left", "right", "back"]


def test_every_face_of_the_crossing_shows_the_way_each_place_lies(plus_world) -> None:
    (point,) = plus_world.scene.decision_points
    centre = np.array(point.position)
    for face in _decision_faces(plus_world):
        heading_in = point.approaches[face.approach] + math.pi
        for place in plus_world.scene.plan.places:
            direction = heading_of(np.array(place.position) - centre)
            turn = wrap_angle(direction - heading_in)
            assert face.arrow_for(place.name) == arrow_class(turn), (face.index, place.name)


def test_every_decision_face_serves_every_place_once(world) -> None:
    names = sorted(p.name for p in world.scene.plan.places)
    for face in _decision_faces(world):
        served = [name for row in face.rows for name in row.places]
        assert sorted(served) == names, face
        assert len({row.arrow for row in face.rows}) == len(face.rows)


def test_each_approach_has_exactly_one_face(world) -> None:
    faces = _decision_faces(world)
    for point in world.scene.decision_points:
        approaches = sorted(f.approach for f in faces if f.decision_point == point.index)
        assert approaches == list(range(len(point.approaches))), point


def test_every_place_has_exactly_one_arrival_face_facing_its_goal(world) -> None:
    arrivals = _arrival_faces(world)
    plan = world.scene.plan
    assert sorted(f.rows[0].places[0] for f in arrivals) == sorted(p.name for p in plan.places)
    for face in arrivals:
        assert face.approach is None and len(face.rows) == 1 and face.rows[0].arrow == "arrival"
        goal = np.array(plan.place(face.rows[0].places[0]).position)
        offset = goal - np.array(face.center[:2])
        assert 0.3 < np.linalg.norm(offset) <= 4.0
        # The goal is in front of the face, nearly straight ahead of it.
        assert offset @ heading_vector(face.normal_heading) > 0.9 * np.linalg.norm(offset)
        assert world.grid.line_of_sight(
            goal, np.array(face.center[:2]) + 0.1 * heading_vector(face.normal_heading)
        )[0]


def test_faces_turn_to_their_approach_and_are_in_sight_from_it(world) -> None:
    points = world.scene.decision_points
    for face in _decision_faces(world):
        point = points[face.decision_point]
        approach = point.approaches[face.approach]
        assert _angle_gap(face.normal_heading, approach) < 1e-3
        # A walker on the approach, 1.5 m before the decision area, is in front of the face and sees it.
        walker = np.array(point.position) + (point.radius + 1.5) * heading_vector(approach)
        assert world.grid.is_navigable(walker)
        centre = np.array(face.center[:2])
        assert (walker - centre) @ heading_vector(face.normal_heading) > 0
        assert world.grid.line_of_sight(walker, centre + 0.1 * heading_vector(face.normal_heading))[0]


def test_hanging_faces_hang_in_the_free_space_above_head_height(world) -> None:
    plan = world.scene.plan
    hanging = [f for f in world.scene.sign_faces if f.mount == "hanging"]
    assert hanging
    obstacles = shapely.union_all([o.polygon for o in plan.obstacles]) if plan.obstacles else None
    for face in hanging:
        centre = Point(face.center[:2])
        assert plan.free_space.contains(centre), face
        assert obstacles is None or not obstacles.contains(centre)
        assert face.center[2] > HEAD_HEIGHT
        assert face.center[2] + face.height / 2 <= plan.wall_height
        # The face's width fits where it hangs.
        assert face.width / 2 <= world.grid.clearance_at(np.array(face.center[:2])) + 0.05


def test_wall_faces_are_on_a_wall(world) -> None:
    plan = world.scene.plan
    walls = [f for f in world.scene.sign_faces if f.mount == "wall"]
    assert walls
    for face in walls:
        centre = Point(face.center[:2])
        assert plan.free_space.contains(centre)
        assert plan.free_space.boundary.distance(centre) <= 0.05
        # The wall is behind the face: a step back along the normal leaves the floor.
        behind = np.array(face.center[:2]) - 0.1 * heading_vector(face.normal_heading)
        assert not plan.free_space.contains(Point(behind))
        assert face.center[2] - face.height / 2 > 0.0
        assert face.center[2] + face.height / 2 < plan.wall_height


def test_a_corner_face_is_on_the_wall_ahead(ell_plan) -> None:
    world = build_world(ell_plan)
    (point,) = world.scene.decision_points
    faces = _decision_faces(world)
    assert len(faces) == 2 and {f.mount for f in faces} == {"wall"}
    for face in faces:
        # Walkers from the east are told "right" for the north place, walkers from the north "left" for east.
        from_east = _angle_gap(point.approaches[face.approach], 0.0) < math.radians(15)
        assert face.arrow_for("North" if from_east else "East") == ("right" if from_east else "left")


def test_corners_can_go_unsigned(ell_plan) -> None:
    world = build_world(ell_plan)
    unsigned = build_world(ell_plan, WorldConfig(signage=SignageConfig(corners=False)))
    assert _decision_faces(world) and not _decision_faces(unsigned)
    assert len(_arrival_faces(unsigned)) == len(ell_plan.places)


def test_hanging_faces_clear_head_height(plus_world) -> None:
    for face in plus_world.scene.sign_faces:
        if face.mount == "hanging":
            assert face.center[2] - face.height / 2 >= HEAD_HEIGHT


def test_an_arrival_face_by_an_end_wall_stays_in_the_building(straight_plan) -> None:
    # The goal 0.3 m from the corridor's east end: still navigable for a 0.2 m agent.
    plan = FloorPlan(
        name="end-goal",
        kind="office",
        free_space=straight_plan.free_space,
        places=(Place("East", "named", (19.7, 1.2)), Place("West", "named", (1.0, 1.2))),
    )
    world = build_world(plan)
    assert world.grid.is_navigable(np.array([19.7, 1.2]))
    for face in _arrival_faces(world):
        assert plan.free_space.contains(Point(face.center[:2])), face


def test_face_normals_are_wrapped_angles(plus_world) -> None:
    for face in plus_world.scene.sign_faces:
        assert -math.pi <= face.normal_heading <= math.pi, face


def test_corner_faces_point_only_round_the_corner_or_back(small_building_world) -> None:
    points = small_building_world.scene.decision_points
    for face in _decision_faces(small_building_world):
        point = points[face.decision_point]
        if point.kind != "corner":
            continue
        heading_in = point.approaches[face.approach] + math.pi
        (other,) = [a for i, a in enumerate(point.approaches) if i != face.approach]
        allowed = {"back", arrow_class(wrap_angle(other - heading_in))}
        assert {row.arrow for row in face.rows} <= allowed, (point.position, face.rows)
