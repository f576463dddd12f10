"""The oracle: it follows the reference path to the goal, reaches the goal from anywhere, and never loops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from signnav.episodes.sampling import EpisodeSampler, EpisodeSamplingConfig
from signnav.geometry import Action, Pose2, wrap_angle
from signnav.metrics import clean_path, ndtw
from signnav.navigation.paths import geodesic_field
from signnav.navigation.tiled_field import TiledField
from signnav.sim.agent import step
from signnav.sim.oracle import GoalFieldCache, Oracle, OracleConfig


def rollout(oracle: Oracle, pose: Pose2, max_actions: int = 600) -> tuple[Pose2, np.ndarray, list[Action]]:
    """Step the oracle's actions from ``pose`` until it stops; the final pose, the cleaned path, the actions.

    Fails if a pose comes back (the oracle would loop) or the oracle does not stop within ``max_actions``.
    """
    seen, positions, actions = set(), [pose.position], []
    for _ in range(max_actions):
        key = (round(pose.x, 9), round(pose.y, 9), round(pose.heading, 9))
        assert key not in seen, f"the oracle came back to {pose}"
        seen.add(key)
        action = oracle.action(pose)
        actions.append(action)
        if action == Action.STOP:
            return pose, clean_path(np.array(positions)), actions
        pose = step(oracle.grid, pose, action).pose
        positions.append(pose.position)
    raise AssertionError(f"the oracle did not stop within {max_actions} actions")


@pytest.fixture(scope="module")
def episodes(small_building_world):
    world = small_building_world
    sampler = EpisodeSampler("test-building", world.scene.plan.places, world.grid, world.planner)
    config = EpisodeSamplingConfig(min_geodesic=4.0, max_geodesic=20.0)
    return sampler.sample(6, config, np.random.default_rng(3))


@pytest.fixture(scope="module")
def fields() -> GoalFieldCache:
    return GoalFieldCache()


def _oracle(world, episode, fields, with_path: bool = True) -> Oracle:
    field = fields.field(episode.scene_id, world.grid, episode.goal.position)
    return Oracle(
        world.grid, episode.goal.position, episode.reference_path if with_path else None, field=field
    )


def test_oracle_follows_the_reference_path_to_the_goal(small_building_world, episodes, fields) -> None:
    for episode in episodes:
        oracle = _oracle(small_building_world, episode, fields)
        start = Pose2(episode.start_position[0], episode.start_position[1], episode.start_heading)
        final, path, _ = rollout(oracle, start)
        goal = np.asarray(episode.goal.position[:2])
        assert np.linalg.norm(final.position - goal) <= episode.goal.radius
        assert ndtw(path, episode.reference_path[:, :2]) >= 0.9


@pytest.mark.parametrize("with_path", [True, False])
def test_oracle_reaches_the_goal_from_poses_off_the_path(
    small_building_world, episodes, fields, with_path
) -> None:
    grid = small_building_world.grid
    rng = np.random.default_rng(11)
    cells = np.argwhere(grid.navigable)
    for episode in episodes[:4]:
        oracle = _oracle(small_building_world, episode, fields, with_path)
        goal = np.asarray(episode.goal.position[:2])
        for _ in range(2):
            xy = grid.to_world(cells[rng.integers(len(cells))])
            final, _, _ = rollout(oracle, Pose2(xy[0], xy[1], float(rng.uniform(-math.pi, math.pi))))
            assert np.linalg.norm(final.position - goal) <= episode.goal.radius


def test_oracle_without_a_path_takes_the_geodesic_round_a_corner(plus_world) -> None:
    east, north = np.array([9.0, 0.0]), np.array([0.0, 9.0])
    oracle = Oracle(plus_world.grid, north)
    # Round the junction's corner at (1, 1), where the navigable space of the two arms meets.
    geodesic = 2 * math.hypot(8.0, 1.0)
    assert oracle.distance_to_goal(east) == pytest.approx(geodesic, abs=0.15)
    final, path, _ = rollout(oracle, Pose2(east[0], east[1], math.pi / 2))
    assert np.linalg.norm(final.position - north) <= oracle.config.stop_distance + 0.05
    assert len(path) - 1 <= math.ceil((geodesic - oracle.config.stop_distance) / 0.25) + 4


def test_distance_to_path_is_to_the_nearest_point_of_the_reference_polyline(plus_world) -> None:
    east, north = np.array([9.0, 0.0]), np.array([0.0, 9.0])
    path = np.array([east, [4.0, 0.0], [0.0, 0.0], north])  # east to the junction, then north
    oracle = Oracle(plus_world.grid, north, reference_path=path)
    assert oracle.distance_to_path(np.array([6.0, 0.0])) == pytest.approx(0.0)
    assert oracle.distance_to_path(np.array([6.0, 0.4, 0.0])) == pytest.approx(0.4)  # (x, y, z) too
    assert oracle.distance_to_path(np.array([0.3, 5.0])) == pytest.approx(0.3)  # the second leg
    assert oracle.distance_to_path(np.array([-3.0, 0.0])) == pytest.approx(3.0)  # the west arm: the corner
    assert oracle.distance_to_path(np.array([0.0, 11.0])) == pytest.approx(2.0)  # past the goal
    assert oracle.distance_to_path(np.array([-1.0, -1.0])) == pytest.approx(math.sqrt(2.0))
    assert Oracle(plus_world.grid, north).distance_to_path(east) == math.inf  # no reference path


def test_oracle_stops_at_the_goal_and_not_before_the_stop_distance(plus_world) -> None:
    goal = np.array([0.0, 9.0])
    oracle = Oracle(plus_world.grid, goal, config=OracleConfig(stop_distance=0.5))
    for heading in np.linspace(-math.pi, math.pi, 8, endpoint=False):
        assert oracle.action(Pose2(goal[0], goal[1], heading)) == Action.STOP
        assert oracle.action(Pose2(goal[0], goal[1] - 0.3, heading)) == Action.STOP
        # Within the 1 m success radius but beyond the stop distance: it still walks on.
        assert oracle.action(Pose2(goal[0], goal[1] - 0.8, heading)) != Action.STOP
    assert oracle.action(Pose2(goal[0], goal[1] - 0.8, math.pi / 2)) == Action.MOVE_FORWARD


def test_oracle_turns_rather_than_walking_into_a_wall(plus_world, small_building_world) -> None:
    # East arm of the plus, facing the north wall; the goal is north, beyond the wall: go west first.
    oracle = Oracle(plus_world.grid, np.array([0.0, 9.0]))
    facing_wall = Pose2(5.0, 0.9, math.pi / 2)
    assert step(plus_world.grid, facing_wall, Action.MOVE_FORWARD).collided
    assert oracle.action(facing_wall) == Action.TURN_LEFT
    # South corridor of the small building, facing its south wall; the hall is east: turn left.
    hall = next(p for p in small_building_world.scene.plan.places if p.name == "Main hall")
    oracle = Oracle(small_building_world.grid, np.asarray(hall.position))
    assert oracle.action(Pose2(8.0, 0.3, -math.pi / 2)) == Action.TURN_LEFT


def test_turning_in_place_goes_one_way_and_settles_on_a_good_heading(plus_world) -> None:
    # Hysteresis as a pure function of the pose: from every heading at one position the oracle turns one way
    # only (never back and forth), at most half a turn, and settles on one of the nearly best headings.
    oracle = Oracle(plus_world.grid, np.array([0.0, 9.0]))
    position = np.array([5.0, 0.3])
    settled = []
    for k in range(24):
        pose = Pose2(position[0], position[1], float(wrap_angle(0.1 + k * math.radians(15))))
        turns = []
        while (action := oracle.action(pose)) != Action.MOVE_FORWARD:
            turns.append(action)
            pose = step(plus_world.grid, pose, action).pose
        assert len(turns) <= 12 and len(set(turns)) <= 1
        moved = step(plus_world.grid, pose, Action.MOVE_FORWARD).pose.position
        assert oracle.distance_to_goal(position) - oracle.distance_to_goal(moved) > 0.2
        settled.append(pose.heading)
    spread = np.abs(wrap_angle(np.array(settled) - settled[0]))
    assert spread.max() <= math.radians(15) + 1e-9


def test_goal_field_cache_keeps_the_recent_fields(plus_world) -> None:
    grid = plus_world.grid
    cache = GoalFieldCache(max_fields=2)
    east, north, west = (np.asarray(p.position) for p in plus_world.scene.plan.places[:3])
    first = cache.field("plus", grid, east)
    assert (
        cache.field("plus", grid, np.array([*east, 0.0])) is first
    )  # (x, y, z) goals share the (x, y) field
    assert not first.tiles.flags.writeable
    np.testing.assert_array_equal(first.dense(), geodesic_field(grid, east))
    cache.field("plus", grid, north)
    cache.field("plus", grid, east)  # east is now the most recent
    cache.field("plus", grid, west)  # so north goes
    assert len(cache) == 2
    assert cache.field("plus", grid, east) is first
    assert cache.field("other-scene", grid, east) is not first
    oracle = Oracle(grid, east, field=first)
    assert oracle.distance_to_goal(north) == pytest.approx(2 * math.hypot(8.0, 1.0), abs=0.15)


def test_a_tiled_field_and_a_full_one_give_the_same_actions(small_building_world, episodes) -> None:
    grid = small_building_world.grid
    rng = np.random.default_rng(0)
    cells = np.argwhere(grid.navigable)
    for episode in episodes[:3]:
        full = geodesic_field(grid, episode.goal.position[:2])
        tiled = Oracle(
            grid, episode.goal.position, episode.reference_path, field=TiledField.from_dense(grid, full)
        )
        dense = Oracle(grid, episode.goal.position, episode.reference_path, field=full)
        for cell in cells[rng.integers(len(cells), size=200)]:
            x, y = grid.to_world(cell) + rng.uniform(-0.02, 0.02, 2)
            pose = Pose2(x, y, float(rng.uniform(-math.pi, math.pi)))
            assert tiled.action(pose) == dense.action(pose)
            assert tiled.distance_to_goal(pose.position) == float(full[cell[0], cell[1]])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("stop_distance", 0.0),
        ("lookahead_m", -1.0),
        ("on_path_m", -0.1),
        ("heading_slack", math.pi),
        ("progress_slack", -0.01),
        ("collision_penalty", -1.0),
        ("alternative_slack", -0.1),
        ("alternative_slack", math.pi),
    ],
)
def test_bad_oracle_config_names_the_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        OracleConfig(**{field: value})


def test_bad_oracle_inputs_fail_with_a_value_error(plus_world) -> None:
    grid = plus_world.grid
    with pytest.raises(ValueError, match="not navigable"):
        Oracle(grid, np.array([5.0, 5.0]))  # inside the block between two arms
    with pytest.raises(ValueError, match="shape"):
        Oracle(grid, np.array([0.0, 9.0]), field=np.zeros((3, 3), dtype=np.float32))
    with pytest.raises(ValueError, match="reference_path"):
        Oracle(grid, np.array([0.0, 9.0]), reference_path=np.zeros((1, 3)))
    with pytest.raises(ValueError, match="max_fields"):
        GoalFieldCache(max_fields=0)


def test_field_cache_keeps_within_its_memory_bound(small_building_world) -> None:
    grid = small_building_world.grid
    places = [np.asarray(p.position) for p in small_building_world.scene.plan.places[:3]]
    one = TiledField.from_dense(grid, geodesic_field(grid, places[0])).nbytes
    cache = GoalFieldCache(max_fields=10, max_bytes=2 * one)
    for goal in places:
        cache.field("s", grid, goal)
    assert len(cache) == 2 and cache.nbytes <= 2 * one
    again = cache.field("s", grid, places[2])  # the most recent is kept, and not computed again
    assert again is cache.field("s", grid, places[2]) and not again.tiles.flags.writeable


def test_the_second_opinion_keeps_going_where_the_expert_zigzags_and_is_as_good(
    small_building_world, episodes, fields
) -> None:
    """Along the expert's own episodes here, its second opinion (15 degrees of heading slack) differs only by
    going forward where the expert turns, and taking it there and then following the expert costs no extra
    action in most such states (what lets training count either as right)."""
    world = small_building_world
    differ = as_good = agree = 0
    for episode in episodes:
        oracle = _oracle(world, episode, fields)
        strict = Oracle(
            world.grid,
            episode.goal.position,
            episode.reference_path,
            OracleConfig(alternative_slack=0.0),
            field=oracle.field,
        )
        _, _, expert = rollout(oracle, Pose2(*episode.start_position[:2], episode.start_heading))
        pose = Pose2(*episode.start_position[:2], episode.start_heading)
        for t, action in enumerate(expert):
            assert oracle.action(pose) == action and strict.alternative(pose) == action
            other = oracle.alternative(pose)
            if other == action:
                agree += 1
            else:
                differ += 1
                assert action in (Action.TURN_LEFT, Action.TURN_RIGHT) and other == Action.MOVE_FORWARD
                _, _, rest = rollout(oracle, step(world.grid, pose, other).pose)
                as_good += 1 + len(rest) <= len(expert) - t
            if action == Action.STOP:
                break
            pose = step(world.grid, pose, action).pose
    assert differ > 0.1 * (differ + agree)  # the default expert's turns are often a choice
    assert as_good >= 0.75 * differ  # 78 of 95 here


def test_the_second_opinion_is_the_expert_with_more_heading_slack_weighed_once(
    small_building_world, episodes, fields
) -> None:
    """``actions`` gives both answers from one weighing of the moves: the expert's, and the one an expert
    configured with the second opinion's slack gives, on and off the path, from any heading."""
    world, rng = small_building_world, np.random.default_rng(5)
    differ = 0
    for episode in episodes:
        oracle = _oracle(world, episode, fields)
        slack = oracle.config.alternative_slack
        looser = Oracle(
            world.grid,
            episode.goal.position,
            episode.reference_path,
            OracleConfig(heading_slack=slack),
            field=oracle.field,
        )
        for point in np.asarray(episode.reference_path)[:, :2]:
            for noise in (0.0, 0.3, 1.5):  # on the path, near it, mostly off it
                xy = point + rng.normal(0.0, noise, 2)
                pose = Pose2(float(xy[0]), float(xy[1]), float(rng.uniform(-math.pi, math.pi)))
                both = oracle.actions(pose)
                assert both == (oracle.action(pose), looser.action(pose))
                assert both[1] == oracle.alternative(pose)
                differ += both[0] != both[1]
    assert differ > 0


def test_rollout_drives_the_expert_to_its_stop_within_a_budget(
    small_building_world, episodes, fields
) -> None:
    world = small_building_world
    episode = episodes[0]
    oracle = _oracle(world, episode, fields)
    start = Pose2(*episode.start_position[:2], episode.start_heading)
    end, path, actions = rollout(oracle, start)  # the test's own stepping, with its loop check
    ending = oracle.rollout(start)
    assert ending.stopped and ending.actions == actions and ending.pose == end
    np.testing.assert_array_equal(ending.positions[0], start.position)
    assert np.linalg.norm(ending.positions[-1] - np.asarray(episode.goal.position[:2])) <= 1.0
    assert len(ending.positions) == 1 + sum(a == Action.MOVE_FORWARD for a in actions)  # nothing blocks it
    short = oracle.rollout(start, max_actions=5)
    assert not short.stopped and short.actions == actions[:5]
    turned = oracle.rollout(start, first=Action.TURN_LEFT)  # handing over after one other action
    assert turned.stopped and turned.actions[0] == Action.TURN_LEFT
    assert turned.actions[1:] == oracle.rollout(step(world.grid, start, Action.TURN_LEFT).pose).actions
    with pytest.raises(ValueError, match="max_actions"):
        oracle.rollout(start, max_actions=0)
