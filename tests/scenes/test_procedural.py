"""Procedural floor plans: the rules the rest of the pipeline relies on, checked the way a user would."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
import shapely
from shapely.geometry import Point

from signnav.geometry import heading_vector
from signnav.scenes.floorplan import OBSTACLE_KINDS, REGION_KINDS, FloorPlan
from signnav.scenes.procedural import ProceduralConfig, generate_floor_plan

KINDS = ("hospital", "airport", "office")
# Airports are wide open halls and concourses, so they hold fewer places per square metre.
PLACE_CATEGORIES = {
    "gate", "department", "room", "lifts", "stairs", "toilets", "exit", "reception", "cafe", "meeting",
    "office", "ward", "dead_end", "hall", "named",
}  # fmt: skip
PLACES_PER_M2 = {"hospital": 1 / 70, "office": 1 / 70, "airport": 1 / 130}


def make(kind: str, area: float = 1000.0, seed: int = 0, **kwargs) -> FloorPlan:
    return generate_floor_plan(
        ProceduralConfig(kind, target_area_m2=area, **kwargs), np.random.default_rng(seed)
    )


@pytest.fixture(
    scope="module",
    params=[(k, a, s) for k in KINDS for a in (300.0, 1000.0, 3000.0) for s in (0, 1)],
    ids=lambda p: f"{p[0]}-{int(p[1])}-seed{p[2]}",
)
def plan_case(request) -> tuple[FloorPlan, float]:
    kind, area, seed = request.param
    return make(kind, area, seed), area


def test_free_space_is_one_valid_part(plan_case):
    plan, _ = plan_case
    assert len(plan.free_space.geoms) == 1
    assert plan.free_space.is_valid


def test_floor_area_within_15_percent_of_target(plan_case):
    plan, area = plan_case
    assert abs(plan.floor_area_m2 / area - 1.0) <= 0.15


def test_building_starts_near_origin_in_positive_quadrant(plan_case):
    plan, _ = plan_case
    x0, y0, _, _ = plan.bounds
    assert 0.0 < x0 <= 2.0 and 0.0 < y0 <= 2.0


def test_places_count_unique_names_clearance_and_spacing(plan_case):
    plan, area = plan_case
    assert len(plan.places) >= max(8, int(area * PLACES_PER_M2[plan.kind]))
    names = [p.name for p in plan.places]
    assert len(set(names)) == len(names)
    assert {p.category for p in plan.places} <= PLACE_CATEGORIES
    clear = plan.walkable().buffer(-0.6)
    points = np.array([p.position for p in plan.places])
    assert all(clear.contains(Point(p)) for p in points)
    gaps = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    assert gaps[~np.eye(len(points), dtype=bool)].min() >= 3.0 - 1e-6
    region_names = {r.name for r in plan.regions}
    assert all(p.region is None or p.region in region_names for p in plan.places)


def test_places_are_spread_over_the_building(plan_case):
    plan, _ = plan_case
    in_region = {}
    for p in plan.places:
        in_region[p.region] = in_region.get(p.region, 0) + 1
    assert max(in_region.values()) <= max(4, 0.3 * len(plan.places))
    points = np.array([p.position for p in plan.places])
    x0, y0, x1, y1 = plan.bounds
    assert np.ptp(points[:, 0]) > 0.5 * (x1 - x0) and np.ptp(points[:, 1]) > 0.5 * (y1 - y0)


def test_obstacles_leave_every_passage_open(plan_case):
    plan, _ = plan_case
    assert plan.obstacles
    inner = plan.free_space.buffer(-1.2 + 1e-6)
    polygons = [o.polygon for o in plan.obstacles]
    for o in plan.obstacles:
        assert o.kind in OBSTACLE_KINDS
        assert plan.free_space.contains(o.polygon)
        assert inner.contains(o.polygon), "closer than 1.2 m to a wall"
    tree = shapely.STRtree(polygons)
    pairs = tree.query(polygons, predicate="dwithin", distance=1.2 - 1e-6)
    assert np.all(pairs[0] == pairs[1]), "two obstacles closer than 1.2 m"
    goals = shapely.points([p.position for p in plan.places])
    assert shapely.distance(goals[:, None], np.array(polygons)[None, :]).min() >= 1.0 - 1e-6
    openings = shapely.points([d.position for d in plan.doors])
    assert shapely.distance(openings[:, None], np.array(polygons)[None, :]).min() > 0.5
    assert len(plan.walkable().geoms if hasattr(plan.walkable(), "geoms") else [1]) == 1


def test_obstacle_heights_follow_their_kind(plan_case):
    plan, _ = plan_case
    expected = {"pillar": plan.wall_height, "bench": 0.45, "counter": 1.1, "planter": 0.9}
    for o in plan.obstacles:
        if o.kind in expected:
            assert o.height == pytest.approx(expected[o.kind])


def test_open_doors_are_wide_passages_through_walls(plan_case):
    plan, _ = plan_case
    assert plan.doors
    for d in plan.doors:
        assert d.width >= 1.0 and 0.15 <= d.depth <= 0.3
        assert plan.free_space.contains(Point(d.position))
        step = (d.depth / 2 + 0.3) * heading_vector(d.heading)
        for sign in (1, -1):
            assert plan.free_space.contains(Point(np.asarray(d.position) + sign * step))
        # A wall on both sides of the opening, just beyond its jambs.
        across = (d.width / 2 + 0.05) * heading_vector(d.heading + math.pi / 2)
        jambs = [Point(np.asarray(d.position) + s * across) for s in (1, -1)]
        assert not all(plan.free_space.contains(j) for j in jambs)


def test_closed_doors_sit_on_walls_facing_the_free_space(plan_case):
    plan, _ = plan_case
    assert plan.closed_doors
    boundary = plan.free_space.boundary
    for d in plan.closed_doors:
        assert boundary.distance(Point(d.position)) < 0.02
        assert plan.free_space.contains(Point(np.asarray(d.position) + 0.3 * heading_vector(d.heading)))
        assert 0.15 <= d.depth <= 0.3


def test_regions_have_known_kinds_and_corridors_are_wide(plan_case):
    plan, _ = plan_case
    kinds = {r.kind for r in plan.regions}
    assert kinds <= set(REGION_KINDS)
    for r in plan.regions:
        assert r.polygon.difference(plan.free_space).area < 1e-3
        if r.kind == "corridor":
            x0, y0, x1, y1 = r.polygon.bounds
            assert min(x1 - x0, y1 - y0) >= 1.8 - 1e-6
    assert len({r.name for r in plan.regions}) == len(plan.regions)


def test_corridor_network_has_a_loop(plan_case):
    plan, _ = plan_case
    assert sum(len(p.interiors) for p in plan.free_space.geoms) >= 1


def test_kind_character():
    hospital, airport, office = (make(k, 1000.0, 3) for k in KINDS)
    assert {"corridor", "lobby"} <= {r.kind for r in hospital.regions}
    assert any(r.kind == "corridor" and 2.2 <= min(_size(r)) <= 3.0 for r in hospital.regions)
    assert sum(r.kind == "corridor" for r in hospital.regions) >= 4
    concourse = [r for r in airport.regions if r.kind == "concourse"]
    assert concourse and all(8.0 <= min(_size(r)) <= 20.0 for r in concourse)
    assert {"gate", "pier", "hall"} <= {r.kind for r in airport.regions}
    assert sum(p.category == "gate" for p in airport.places) >= 4
    assert {"open_plan", "lobby", "corridor"} <= {r.kind for r in office.regions}
    assert {"Lifts", "Stairs", "Reception"} <= {p.name.split(" ")[0] for p in office.places}
    assert any(o.kind == "clutter" for o in office.obstacles)


def test_most_side_rooms_are_closed_but_enough_are_open():
    plan = make("hospital", 1000.0, 0)
    rooms = [r for r in plan.regions if r.kind in ("room", "ward")]
    assert 8 <= len(rooms) <= 25
    assert len(plan.closed_doors) > len(rooms)


def test_same_seed_same_plan_and_different_seeds_differ():
    for kind in KINDS:
        a, b, c = make(kind, 600.0, 7), make(kind, 600.0, 7), make(kind, 600.0, 8)
        assert json.dumps(a.to_dict()) == json.dumps(b.to_dict())
        assert json.dumps(a.to_dict()["free_space"]) != json.dumps(c.to_dict()["free_space"])


def test_round_trip_through_dict():
    plan = make("airport", 800.0, 2)
    again = FloorPlan.from_dict(json.loads(json.dumps(plan.to_dict())))
    assert json.dumps(again.to_dict()) == json.dumps(plan.to_dict())


def test_style_varies_within_a_kind_and_suits_it():
    for kind, patterns in (
        ("hospital", {"tiles", "terrazzo"}),
        ("airport", {"tiles", "terrazzo"}),
        ("office", {"carpet", "wood"}),
    ):
        styles = [make(kind, 300.0, s).style for s in range(3)]
        assert {s.floor_pattern for s in styles} <= patterns
        assert len({s.wall_color for s in styles}) == 3
        assert all(0.0 <= c <= 1.0 for s in styles for c in s.accent_color)


def test_metadata_and_name():
    plan = make("hospital", 500.0, 0, layout="ring")
    assert plan.metadata == {"generator": "hospital", "target_area_m2": 500.0, "layout": "ring"}
    assert plan.name == "hospital-procedural" and plan.kind == "hospital"
    named = make("office", 400.0, 0, name="office-007", wall_height=2.8)
    assert named.name == "office-007" and named.wall_height == 2.8


def test_hospital_ladder_and_ring_both_loop():
    for layout in ("ladder", "ring"):
        plan = make("hospital", 1500.0, 4, layout=layout)
        assert plan.metadata["layout"] == layout
        assert sum(len(p.interiors) for p in plan.free_space.geoms) >= 2


def test_unfurnished_plan_has_no_obstacles():
    plan = make("office", 1000.0, 0, furnish=False)
    assert not plan.obstacles and abs(plan.floor_area_m2 / 1000.0 - 1.0) <= 0.15


@pytest.mark.parametrize("kind", KINDS)
def test_largest_size_is_accurate_and_fast(kind):
    start = time.perf_counter()
    plan = make(kind, 10000.0, 5)
    elapsed = time.perf_counter() - start
    assert elapsed < 10.0
    assert abs(plan.floor_area_m2 / 10000.0 - 1.0) <= 0.15
    assert len(plan.free_space.geoms) == 1
    assert len(plan.places) >= int(10000.0 * PLACES_PER_M2[kind])


@pytest.mark.parametrize("kind", KINDS)
def test_default_size_is_fast(kind):
    start = time.perf_counter()
    make(kind, 1000.0, 11)
    assert time.perf_counter() - start < 1.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"kind": "castle"}, "kind"),
        ({"kind": "office", "target_area_m2": 200.0}, "target_area_m2"),
        ({"kind": "office", "target_area_m2": 20000.0}, "target_area_m2"),
        ({"kind": "hospital", "wall_height": 0.5}, "wall_height"),
        ({"kind": "airport", "layout": "ring"}, "layout"),
        ({"kind": "office", "area_per_place_m2": 5.0}, "area_per_place_m2"),
    ],
)
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ProceduralConfig(**kwargs)


def _size(region) -> tuple[float, float]:
    x0, y0, x1, y1 = region.polygon.bounds
    return (x1 - x0, y1 - y0)
