"""Small floor plans built here from shapely boxes, and the worlds built from them, shared by the tests.

Every corridor is ``CORRIDOR_WIDTH`` wide and every wall lies on a multiple of 0.05 m, so that walls fall on
cell edges of the default 0.05 m navigation grid (a test about walls between cell edges builds its own plan).
Places sit on the middle line of a corridor, a metre from its end, or in the middle of a room or hall.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import shapely
from shapely.geometry import box

from signnav.datasets import BuildConfig, build_dataset
from signnav.scenes.floorplan import Door, FloorPlan, Obstacle, Place
from signnav.signage.world import World, build_world

CORRIDOR_WIDTH = 2.4
WALL_THICKNESS = 0.2
DOOR_WIDTH = 1.0
HALF = CORRIDOR_WIDTH / 2


# The tiny START that the training and agent tests train, run and score (32 x 32 frames, D = 32, k = 3): a
# plain dict of model config fields, so that tests without torch can import it too.
TINY_MODEL = {
    "image_height": 32,
    "image_width": 32,
    "cnn_channels": [8, 16],
    "patch_cells": 2,
    "hidden_size": 32,
    "spatial_depth": 1,
    "spatial_heads": 2,
    "temporal_depth": 1,
    "temporal_heads": 2,
    "history_length": 3,
    "hint_channels": [8, 16],
    "hint_size": 16,
}


def _plan(name: str, parts: list, places: tuple[Place, ...], **fields) -> FloorPlan:
    return FloorPlan(name=name, kind="office", free_space=shapely.union_all(parts), places=places, **fields)


def _door_between(x: float, y_wall: float) -> tuple:
    """A door opening of DOOR_WIDTH centred on ``x`` through a wall whose south face is at ``y_wall``."""
    opening = box(x - DOOR_WIDTH / 2, y_wall, x + DOOR_WIDTH / 2, y_wall + WALL_THICKNESS)
    door = Door((x, y_wall + WALL_THICKNESS / 2), DOOR_WIDTH, math.pi / 2, WALL_THICKNESS)
    return opening, door


@pytest.fixture(scope="session")
def plus_plan() -> FloorPlan:
    """Two corridors crossing at the origin (a 4-way junction), arms 10 m long; a place at each arm's end."""
    return _plan(
        "test-plus",
        [box(-10, -HALF, 10, HALF), box(-HALF, -10, HALF, 10)],
        (
            Place("East", "named", (9.0, 0.0)),
            Place("North", "named", (0.0, 9.0)),
            Place("West", "named", (-9.0, 0.0)),
            Place("South", "named", (0.0, -9.0)),
        ),
    )


@pytest.fixture(scope="session")
def tee_plan() -> FloorPlan:
    """An east-west corridor with a stem going south from x = 0: a T junction at the origin."""
    return _plan(
        "test-tee",
        [box(-10, -HALF, 10, HALF), box(-HALF, -10, HALF, HALF)],
        (
            Place("East", "named", (9.0, 0.0)),
            Place("West", "named", (-9.0, 0.0)),
            Place("South", "named", (0.0, -9.0)),
        ),
    )


@pytest.fixture(scope="session")
def ell_plan() -> FloorPlan:
    """An L-shaped corridor: 12 m east and 12 m north from a corner square at [0, 2.4]^2."""
    return _plan(
        "test-ell",
        [box(0, 0, 12, CORRIDOR_WIDTH), box(0, 0, CORRIDOR_WIDTH, 12)],
        (Place("East", "named", (11.0, HALF)), Place("North", "named", (HALF, 11.0))),
    )


@pytest.fixture(scope="session")
def straight_plan() -> FloorPlan:
    """A straight 20 m corridor with a place near each end."""
    return _plan(
        "test-straight",
        [box(0, 0, 20, CORRIDOR_WIDTH)],
        (Place("East", "named", (19.0, HALF)), Place("West", "named", (1.0, HALF))),
    )


@pytest.fixture(scope="session")
def door_room_plan() -> FloorPlan:
    """A 20 m corridor with a 6 m x 5 m room north of it, through a 1.0 m door (x 8.5-9.5) in a 0.2 m wall."""
    opening, door = _door_between(9.0, CORRIDOR_WIDTH)
    room = box(6, CORRIDOR_WIDTH + WALL_THICKNESS, 12, CORRIDOR_WIDTH + WALL_THICKNESS + 5)
    return _plan(
        "test-door-room",
        [box(0, 0, 20, CORRIDOR_WIDTH), opening, room],
        (
            Place("East", "named", (19.0, HALF)),
            Place("West", "named", (1.0, HALF)),
            Place("Room", "room", (9.0, 5.5)),
        ),
        doors=(door,),
    )


@pytest.fixture(scope="session")
def small_building_plan() -> FloorPlan:
    """A 34 m x 25 m office: a loop of corridors, a stub with stairs, a room through a door, a hall.

    The loop is a south corridor (y 0-2.4) and a north one (y 12-14.4) joined by a west and a middle corridor
    (x 0-2.4 and 12-14.4): two corners and two T junctions. A stub runs south from the south corridor at
    x = 6 (a T junction), a room opens north of the north corridor through a 1.0 m door at x = 7 (another),
    and the south corridor runs east into a 10 m x 10 m hall with a pillar (3 m tall) and a bench (0.45 m).
    """
    opening, door = _door_between(7.0, 12 + CORRIDOR_WIDTH)
    room_south = 12 + CORRIDOR_WIDTH + WALL_THICKNESS
    return _plan(
        "test-building",
        [
            box(0, 0, 24, CORRIDOR_WIDTH),
            box(0, 12, 24, 12 + CORRIDOR_WIDTH),
            box(0, 0, CORRIDOR_WIDTH, 12 + CORRIDOR_WIDTH),
            box(12, 0, 12 + CORRIDOR_WIDTH, 12 + CORRIDOR_WIDTH),
            box(6 - HALF, -6, 6 + HALF, 0),
            box(24, -4, 34, 6),
            opening,
            box(4, room_south, 10, room_south + 5),
        ],
        (
            Place("Room A", "room", (7.0, 17.0)),
            Place("Main hall", "hall", (31.0, -1.0)),
            Place("North end", "dead_end", (23.0, 12 + HALF)),
            Place("Stairs", "stairs", (6.0, -5.0)),
        ),
        obstacles=(
            Obstacle("pillar", box(28.5, 0.5, 29.5, 1.5), 3.0),
            Obstacle("bench", box(30.5, 3.5, 32.5, 4.0), 0.45),
        ),
        doors=(door,),
    )


@pytest.fixture(scope="session")
def small_building_world(small_building_plan: FloorPlan) -> World:
    """The small building with its decision points, signs, grid, graph and planner (about 1 s to build)."""
    return build_world(small_building_plan)


@pytest.fixture(scope="session")
def plus_world(plus_plan: FloorPlan) -> World:
    return build_world(plus_plan)


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """The tiny preset built with seed 3 (about 30 s), once per session; tests must not change it."""
    out = tmp_path_factory.mktemp("data") / "tiny"
    build_dataset(BuildConfig(preset="tiny", out=out, seed=3, progress=False))
    return out
