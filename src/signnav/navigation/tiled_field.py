"""A geodesic distance field stored by tiles: only the parts of the grid where an agent can be.

A field of :func:`signnav.navigation.paths.geodesic_field` is the grid's size, and most of a big building's
grid is walls, rooms' furniture and the space between its wings, where the field is ``inf``. A
:class:`TiledField` keeps the ``TILE`` x ``TILE`` tiles of the grid that hold a navigable cell, with the same
float32 values, and reads any cell in constant time (:func:`tiled_value`, compiled): on the long-horizon
preset's 10,000 m2 hospitals about a third of the memory of the full array. Every field of one grid shares
one tile index.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from signnav.navigation.grid import NavGrid

TILE = 8


@dataclass(frozen=True)
class TiledField:
    """A (rows, cols) float32 field with the tiles that hold no navigable cell left out (they
    are all ``inf``).

    Attributes:
        shape: (rows, cols) of the grid.
        index: (ceil(rows / TILE), ceil(cols / TILE)) int32: each tile's place in ``tiles``, -1 if left out;
            shared by the fields of one grid.
        tiles: (N, TILE, TILE) float32 values of the kept tiles, read-only; cells beyond the
            grid's edge are inf.
    """

    shape: tuple[int, int]
    index: np.ndarray
    tiles: np.ndarray

    @classmethod
    def from_dense(cls, grid: NavGrid, field: np.ndarray) -> TiledField:
        """Tile ``field`` (the grid's shape, ``inf`` wherever the grid is not navigable)."""
        if field.shape != grid.shape:
            raise ValueError(f"field has shape {field.shape}, the grid {grid.shape}")
        index, kept = tile_index(grid)
        rows, cols = index.shape
        padded = np.full((rows * TILE, cols * TILE), np.inf, dtype=np.float32)
        padded[: field.shape[0], : field.shape[1]] = field
        blocks = padded.reshape(rows, TILE, cols, TILE).transpose(0, 2, 1, 3)
        left_out = index < 0
        if left_out.any() and not np.isinf(blocks[left_out]).all():
            raise ValueError("field has finite values where the grid has no navigable cell")
        tiles = blocks[kept[:, 0], kept[:, 1]]
        tiles = np.ascontiguousarray(tiles)
        tiles.flags.writeable = False
        return cls(grid.shape, index, tiles)

    def dense(self) -> np.ndarray:
        """The field as a full (rows, cols) float32 array."""
        rows, cols = self.index.shape
        padded = np.full((rows, cols, TILE, TILE), np.inf, dtype=np.float32)
        kept = self.index >= 0
        padded[kept] = self.tiles[self.index[kept]]
        full = padded.transpose(0, 2, 1, 3).reshape(rows * TILE, cols * TILE)
        return full[: self.shape[0], : self.shape[1]].copy()

    @property
    def nbytes(self) -> int:
        """Memory of this field's values (the shared index not counted)."""
        return int(self.tiles.nbytes)

    def at(self, grid: NavGrid, xy: np.ndarray) -> np.ndarray:
        """Values (float64) at world points (..., 2), from the cell each falls in; inf off the grid."""
        xy = np.asarray(xy, dtype=np.float64)
        flat = np.ascontiguousarray(xy.reshape(-1, 2))
        out = np.empty(len(flat))
        _values(self.index, self.tiles, *grid.frame(), flat, out)
        return out.reshape(xy.shape[:-1])


def tile_index(grid: NavGrid) -> tuple[np.ndarray, np.ndarray]:
    """(index, kept): the tile index of the grid's fields and the (tile row, tile col) of each kept tile, in
    order; computed once per grid."""
    cached = grid.__dict__.get("_field_tiles")
    if cached is None:
        rows, cols = -(-grid.shape[0] // TILE), -(-grid.shape[1] // TILE)
        navigable = np.zeros((rows * TILE, cols * TILE), dtype=bool)
        navigable[: grid.shape[0], : grid.shape[1]] = grid.navigable
        occupied = navigable.reshape(rows, TILE, cols, TILE).any(axis=(1, 3))
        kept = np.argwhere(occupied)
        index = np.full((rows, cols), -1, dtype=np.int32)
        index[kept[:, 0], kept[:, 1]] = np.arange(len(kept), dtype=np.int32)
        index.flags.writeable = False
        cached = (index, kept)
        grid.__dict__["_field_tiles"] = cached
    return cached


@numba.njit(cache=True)
def tiled_value(index, tiles, ox, oy, res, x, y) -> float:
    """The field's value in the cell of world point (x, y) (cell rule of ``NavGrid.to_cell``); inf off the
    grid or in a tile left out."""
    col = int(math.floor((x - ox) / res))
    row = int(math.floor((y - oy) / res))
    if row < 0 or col < 0:
        return np.inf
    tile_row, tile_col = row // TILE, col // TILE
    if tile_row >= index.shape[0] or tile_col >= index.shape[1]:
        return np.inf
    k = index[tile_row, tile_col]
    if k < 0:
        return np.inf
    return tiles[k, row % TILE, col % TILE]


@numba.njit(cache=True)
def _values(index, tiles, ox, oy, res, xy, out) -> None:
    for k in range(xy.shape[0]):
        out[k] = tiled_value(index, tiles, ox, oy, res, xy[k, 0], xy[k, 1])
