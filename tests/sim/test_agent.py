"""The agent's body: turns, forward moves, and walls that it slides along but never passes through."""

from __future__ import annotations

import math

import numpy as np
import pytest

from signnav.geometry import Action, Pose2
from signnav.sim.agent import MotionConfig, step


def test_forward_in_open_floor_moves_a_quarter_metre(plus_world) -> None:
    grid = plus_world.grid
    centre = np.asarray([p for p in plus_world.scene.decision_points if p.has_choice][0].position)
    result = step(grid, Pose2(centre[0], centre[1], 0.0), Action.MOVE_FORWARD)
    assert not result.collided
    assert result.pose.x == pytest.approx(centre[0] + 0.25) and result.pose.y == pytest.approx(centre[1])


def test_turns_change_heading_by_15_degrees_and_stop_changes_nothing(plus_world) -> None:
    grid, pose = plus_world.grid, Pose2(0.0, 0.0, 0.0)
    left = step(grid, pose, Action.TURN_LEFT).pose
    right = step(grid, pose, Action.TURN_RIGHT).pose
    assert left.heading == pytest.approx(math.radians(15)) and right.heading == pytest.approx(
        math.radians(-15)
    )
    assert (left.x, left.y) == (0.0, 0.0)
    assert step(grid, pose, Action.STOP).pose == pose


def test_an_action_outside_the_space_is_refused(plus_world) -> None:
    with pytest.raises(ValueError):
        step(plus_world.grid, Pose2(0.0, 0.0, 0.0), 7)


def test_walking_into_a_wall_at_an_angle_slides_along_it(small_building_world) -> None:
    grid = small_building_world.grid
    # South corridor of the small building (y 0-2.4): head east-south-east, 30 degrees into the south wall.
    pose = Pose2(8.0, 0.5, math.radians(-30))
    for _ in range(12):
        result = step(grid, pose, Action.MOVE_FORWARD)
        pose = result.pose
    assert pose.x > 9.5  # it kept going along the wall
    assert pose.y >= grid.agent_radius - 0.05  # and never went into it


def test_walking_straight_into_a_wall_stops_at_it(small_building_world) -> None:
    grid = small_building_world.grid
    pose = Pose2(8.0, 1.2, -math.pi / 2)
    for _ in range(10):
        pose = step(grid, pose, Action.MOVE_FORWARD).pose
    assert pose.y == pytest.approx(grid.agent_radius, abs=0.1)
    assert step(grid, pose, Action.MOVE_FORWARD).collided


@pytest.mark.parametrize("slide", [True, False])
def test_no_action_sequence_passes_through_a_wall(small_building_world, slide: bool) -> None:
    # Property: from random navigable poses, random action sequences keep the centre on navigable cells and
    # never cross a wall (each forward move is short, so crossing one would need a step through a wall).
    grid = small_building_world.grid
    rng = np.random.default_rng(0)
    cells = np.argwhere(grid.navigable)
    config = MotionConfig(slide=slide, forward_noise=0.2, turn_noise=0.2)
    for _ in range(40):
        x, y = grid.to_world(cells[rng.integers(len(cells))])
        pose = Pose2(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
        for action in rng.choice([1, 1, 1, 2, 3], size=60):
            before = pose.position
            pose = step(grid, pose, int(action), config, rng).pose
            assert grid.is_navigable(pose.position)
            assert grid.segment_clear(before, pose.position) or np.allclose(before, pose.position)
            assert np.linalg.norm(pose.position - before) <= 0.25 * 1.2 * 3 + 1e-9


def test_motion_config_errors_name_the_field() -> None:
    with pytest.raises(ValueError, match="forward_step"):
        MotionConfig(forward_step=0.0)
    with pytest.raises(ValueError, match="turn_angle"):
        MotionConfig(turn_angle=0.0)
