"""Episode sampling in the small building: distances in range, clear starts, no repeats, seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest

from signnav.episodes.sampling import EpisodeSampler, EpisodeSamplingConfig
from signnav.geometry import polyline_length
from signnav.navigation.paths import field_value
from signnav.signage.world import World

CONFIG = EpisodeSamplingConfig()  # 4-16 m


def _sampler(world: World) -> EpisodeSampler:
    return EpisodeSampler(world.scene.scene_id, world.scene.plan.places, world.grid, world.planner)


@pytest.fixture(scope="module")
def sampler(small_building_world: World) -> EpisodeSampler:
    return _sampler(small_building_world)


@pytest.fixture(scope="module")
def episodes(sampler: EpisodeSampler):
    return sampler.sample(150, CONFIG, np.random.default_rng(0))


def test_the_count_asked_for_in_the_scene(episodes, small_building_world) -> None:
    assert len(episodes) == 150
    names = {p.name for p in small_building_world.scene.plan.places}
    assert {e.scene_id for e in episodes} == {small_building_world.scene.scene_id}
    assert {e.goal.place for e in episodes} == names  # every place is drawn
    for e in episodes:
        place = small_building_world.scene.plan.place(e.goal.place)
        assert e.goal.position == (*place.position, 0.0)
        assert e.goal.radius == CONFIG.goal_radius
        assert -math.pi <= e.start_heading < math.pi


def test_geodesic_distance_is_the_fields_value_at_the_start(episodes, sampler) -> None:
    places = {p.name: p for p in sampler.places}
    for e in episodes:
        field = sampler.field(places[e.goal.place])
        start = np.array(e.start_position[:2])
        assert e.geodesic_distance == pytest.approx(float(field_value(sampler.grid, field, start)))


def test_geodesic_distance_is_within_the_configured_range(episodes) -> None:
    distances = np.array([e.geodesic_distance for e in episodes])
    assert distances.min() >= CONFIG.min_geodesic and distances.max() <= CONFIG.max_geodesic


def test_geodesic_distances_spread_over_the_range(episodes) -> None:
    distances = np.array([e.geodesic_distance for e in episodes])
    # Near the range at worst (see the xfail above), and spread across it.
    assert distances.min() >= CONFIG.min_geodesic - 0.5 and distances.max() <= CONFIG.max_geodesic + 0.5
    thirds = np.histogram(distances, bins=3, range=(CONFIG.min_geodesic, CONFIG.max_geodesic))[0]
    assert (thirds >= 0.15 * len(distances)).all()


def test_mean_reference_length_is_near_the_middle_of_the_range(episodes) -> None:
    middle = (CONFIG.min_geodesic + CONFIG.max_geodesic) / 2
    lengths = np.array([e.reference_length_m for e in episodes])
    assert abs(lengths.mean() - middle) < 1.5


def test_reference_paths_run_from_the_start_to_the_goal_without_a_big_detour(episodes, sampler) -> None:
    for e in episodes:
        path = e.reference_path
        assert path.shape[1] == 3 and (path[:, 2] == 0.0).all()
        np.testing.assert_allclose(path[0], e.start_position)
        np.testing.assert_allclose(path[-1], e.goal.position)
        assert sampler.planner.path_clear(path[:, :2])
        length = polyline_length(path)
        assert e.info["reference_length_m"] == pytest.approx(length, abs=1e-3)
        # 0.25 m steps to the file's millimetre rounding, but for the last step, which ends at the goal.
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        np.testing.assert_allclose(steps[:-1], 0.25, rtol=0.0, atol=1.5e-3)
        assert steps[-1] <= 0.25 + 1.5e-3
        assert 0.97 * e.geodesic_distance <= length <= CONFIG.max_detour * e.geodesic_distance + 1.0


def test_starts_are_navigable_with_the_extra_clearance(episodes, sampler) -> None:
    grid = sampler.grid
    starts = np.array([e.start_position[:2] for e in episodes])
    assert grid.is_navigable(starts).all()
    clearance = grid.sample(grid.clearance, starts)
    assert clearance.min() >= grid.agent_radius + CONFIG.start_clearance
    assert all(e.start_position[2] == 0.0 for e in episodes)


def test_no_start_and_goal_pair_is_drawn_twice(episodes, sampler) -> None:
    pairs = [(e.start_position, e.goal.place) for e in episodes]
    assert len(set(pairs)) == len(pairs)
    # Nor two starts in the same 1 m square of the grid for one destination.
    per_metre = round(1.0 / sampler.grid.resolution)
    squares = [
        (*(sampler.grid.to_cell(np.array(start[:2])) // per_metre).tolist(), place) for start, place in pairs
    ]
    assert len(set(squares)) == len(squares)


def test_exclude_carries_over_between_calls(sampler) -> None:
    used: set = set()
    first = sampler.sample(40, CONFIG, np.random.default_rng(1), exclude=used)
    assert len(used) == 40
    second = sampler.sample(40, CONFIG, np.random.default_rng(1), exclude=used)
    assert len(used) == 80
    pairs = [{(e.start_position, e.goal.place) for e in batch} for batch in (first, second)]
    assert not pairs[0] & pairs[1]


def test_the_same_seed_gives_the_same_episodes(small_building_world) -> None:
    def draw(seed: int):
        # A fresh sampler each time: nothing cached may change the draw.
        return [
            e.to_dict()
            for e in _sampler(small_building_world).sample(30, CONFIG, np.random.default_rng(seed))
        ]

    assert draw(3) == draw(3)
    assert draw(3) != draw(4)


def test_a_building_too_small_for_the_range_is_named(plus_world) -> None:
    far = EpisodeSamplingConfig(min_geodesic=40.0, max_geodesic=50.0)
    with pytest.raises(RuntimeError, match=plus_world.scene.scene_id):
        _sampler(plus_world).sample(5, far, np.random.default_rng(0))


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"min_geodesic": 10.0, "max_geodesic": 5.0}, "min_geodesic"),
        ({"min_geodesic": 0.0}, "min_geodesic"),
        ({"goal_radius": 0.0}, "goal_radius"),
    ],
)
def test_config_errors_name_the_field(fields: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        EpisodeSamplingConfig(**fields)
