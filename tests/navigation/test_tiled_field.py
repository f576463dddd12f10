"""Tiled geodesic fields: the same values as the full array, in less memory."""

from __future__ import annotations

import numpy as np
import pytest

from signnav.navigation.grid import build_nav_grid
from signnav.navigation.paths import geodesic_field
from signnav.navigation.tiled_field import TiledField, tile_index


def test_a_tiled_field_reads_as_the_full_one(small_building_plan) -> None:
    grid = build_nav_grid(small_building_plan)
    goal = grid.to_world(np.argwhere(grid.navigable)[0])
    full = geodesic_field(grid, goal)
    tiled = TiledField.from_dense(grid, full)
    np.testing.assert_array_equal(tiled.dense(), full)
    rng = np.random.default_rng(0)
    x0, y0 = grid.origin
    rows, cols = grid.shape
    # Points all over the grid and beyond its edges, where a field reads inf.
    xy = np.column_stack(
        [
            rng.uniform(x0 - 1.0, x0 + cols * grid.resolution + 1.0, 5000),
            rng.uniform(y0 - 1.0, y0 + rows * grid.resolution + 1.0, 5000),
        ]
    )
    np.testing.assert_array_equal(tiled.at(grid, xy), grid.sample(full, xy, outside=np.inf))
    assert tiled.nbytes < full.nbytes
    assert tile_index(grid)[0] is tiled.index  # one index for every field of a grid


def test_a_field_with_values_off_the_navigable_space_is_refused(small_building_plan) -> None:
    grid = build_nav_grid(small_building_plan)
    with pytest.raises(ValueError, match="finite values"):
        TiledField.from_dense(grid, np.zeros(grid.shape, dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        TiledField.from_dense(grid, np.zeros((3, 3), dtype=np.float32))
