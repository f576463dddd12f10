"""The navigable grid: where an agent of a given radius can stand, and how far it is from the nearest wall.

Grid cell (row r, col c) covers x in [x0 + c*res, x0 + (c+1)*res) and y in [y0 + r*res, y0 + (r+1)*res):
row 0 is the south edge (unlike image rows). Cell centres are the sample points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from signnav.scenes.floorplan import FloorPlan, largest_component, rasterize

# Obstacles at least this tall (m) hide a sign hung above head height from a camera at 1.25 m.
SIGHT_BLOCKING_HEIGHT = 1.8


@dataclass(frozen=True)
class NavGridConfig:
    """How the navigable grid is made.

    Attributes:
        agent_radius: radius of the agent's cylinder, metres; it may not come closer to a wall than this.
        resolution: cell size, metres (0.05 m or finer keeps door passages accurate).
        padding: empty margin around the floor plan's bounds, metres.
    """

    agent_radius: float = 0.2
    resolution: float = 0.05
    padding: float = 0.5

    def __post_init__(self) -> None:
        if not 0.0 < self.agent_radius <= 1.0:
            raise ValueError(f"NavGridConfig.agent_radius must be in (0, 1] m, got {self.agent_radius}")
        if not 0.005 <= self.resolution <= 0.25:
            raise ValueError(f"NavGridConfig.resolution must be in [0.005, 0.25] m, got {self.resolution}")
        if self.padding < 0:
            raise ValueError(f"NavGridConfig.padding must be >= 0, got {self.padding}")


@dataclass(frozen=True)
class NavGrid:
    """Occupancy and clearance of one floor plan, for one agent radius.

    Attributes:
        origin: world (x, y) of the lower-left corner of cell (0, 0).
        resolution: cell size, metres.
        floor: (rows, cols) bool, True where the floor is (walls excluded, obstacles included).
        sight: (rows, cols) bool, floor less the footprints of obstacles tall enough to hide a sign (pillars).
        free: (rows, cols) bool, floor minus obstacle footprints.
        clearance: (rows, cols) float32, metres from a cell centre to the nearest blocked space
            (0 where blocked).
        navigable: (rows, cols) bool, cells where the agent's centre may be: clearance >= agent_radius, in the
            largest connected part.
        agent_radius: metres.
    """

    origin: tuple[float, float]
    resolution: float
    floor: np.ndarray
    sight: np.ndarray
    free: np.ndarray
    clearance: np.ndarray
    navigable: np.ndarray
    agent_radius: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape  # type: ignore[return-value]

    @property
    def navigable_area_m2(self) -> float:
        return float(self.navigable.sum()) * self.resolution**2

    def to_cell(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) to integer (row, col) cells (..., 2); may fall outside the grid."""
        xy = np.asarray(xy, dtype=np.float64)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return np.stack([row, col], axis=-1)

    def to_world(self, cells: np.ndarray) -> np.ndarray:
        """(row, col) cells (..., 2) to the world points (..., 2) of their centres."""
        cells = np.asarray(cells, dtype=np.float64)
        x = self.origin[0] + (cells[..., 1] + 0.5) * self.resolution
        y = self.origin[1] + (cells[..., 0] + 0.5) * self.resolution
        return np.stack([x, y], axis=-1)

    def sample(self, layer: np.ndarray, xy: np.ndarray, outside: float | bool = 0) -> np.ndarray:
        """Nearest-cell lookup of a (rows, cols) layer at world points (..., 2); ``outside`` off the grid."""
        cells = self.to_cell(xy)
        rows, cols = self.shape
        inside = (cells[..., 0] >= 0) & (cells[..., 0] < rows) & (cells[..., 1] >= 0) & (cells[..., 1] < cols)
        out = np.full(cells.shape[:-1], outside, dtype=layer.dtype)
        out[inside] = layer[cells[..., 0][inside], cells[..., 1][inside]]
        return out

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        """Clearance in metres at world points (..., 2), bilinear between cell centres (0 off the grid)."""
        xy = np.asarray(xy, dtype=np.float64)
        coords = np.stack(
            [
                (xy[..., 1] - self.origin[1]) / self.resolution - 0.5,
                (xy[..., 0] - self.origin[0]) / self.resolution - 0.5,
            ]
        )
        return ndimage.map_coordinates(self.clearance, coords.reshape(2, -1), order=1, cval=0.0).reshape(
            xy.shape[:-1]
        )

    def is_navigable(self, xy: np.ndarray) -> np.ndarray:
        """True where the agent's centre may stand, at world points (..., 2)."""
        return self.sample(self.navigable, xy, outside=False)

    def line_of_sight(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """True where nothing tall (wall, pillar) stands between points a and b; (N, 2) inputs give (N,)."""
        a, b = np.atleast_2d(np.asarray(a, dtype=np.float64)), np.atleast_2d(np.asarray(b, dtype=np.float64))
        return self._all_along(self.sight, a, b)

    def wall_line_of_sight(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """True where no wall stands between points a and b (furniture ignored); (N, 2) inputs give (N,)."""
        a, b = np.atleast_2d(np.asarray(a, dtype=np.float64)), np.atleast_2d(np.asarray(b, dtype=np.float64))
        return self._all_along(self.floor, np.broadcast_to(a, b.shape).copy(), b)

    def segment_clear(self, a: np.ndarray, b: np.ndarray, min_clearance: float | None = None) -> bool:
        """True if every point of segment a-b is navigable (and has at least ``min_clearance``, if given)."""
        return bool(self.segments_clear(np.asarray(a)[None], np.asarray(b)[None], min_clearance)[0])

    def segments_clear(self, a: np.ndarray, b: np.ndarray, min_clearance: float | None = None) -> np.ndarray:
        """Vectorised :meth:`segment_clear` over (N, 2) start and end points; returns (N,) bool."""
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        return self._all_along(self.clearance_mask(min_clearance), a, b)

    def clearance_mask(self, min_clearance: float | None) -> np.ndarray:
        """Navigable cells with at least ``min_clearance``, cached per value (a path planner asks often)."""
        if min_clearance is None:
            return self.navigable
        cache = self.__dict__.setdefault("_clearance_masks", {})
        key = round(float(min_clearance), 4)
        if key not in cache:
            cache[key] = self.navigable & (self.clearance >= key)
        return cache[key]

    def _all_along(self, mask: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """True for each segment a[i]-b[i] whose sample points, half a cell apart, all fall on ``mask``."""
        a, b = np.broadcast_arrays(a, b)
        a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
        out = np.empty(len(a), dtype=np.bool_)
        _all_on_mask(mask, *self.frame(), a, b, out)
        return out

    def frame(self) -> tuple[float, float, float]:
        """(x0, y0, resolution) of the grid as floats, for the compiled segment checks."""
        return float(self.origin[0]), float(self.origin[1]), float(self.resolution)


# Segment checks, compiled. A batch of segments is sampled at one set of parameters t in [0, 1], as many as
# the longest segment of the batch needs for samples half a cell apart (so an answer depends on the batch it
# is asked in, as it did when this was vectorised numpy); the arithmetic is numpy's, in its order, so that
# the same cells are sampled: np.linalg.norm, np.linspace(0, 1, steps) and a + (b - a) * t.


@numba.njit(cache=True)
def sample_parameters(longest: float, res: float) -> np.ndarray:
    """The parameters t in [0, 1] of samples half a cell apart along a segment of length ``longest`` (m)."""
    steps = max(2, int(math.ceil(longest / (0.5 * res))) + 1)
    step = 1.0 / (steps - 1)
    t = np.empty(steps)
    for j in range(steps - 1):
        t[j] = j * step
    t[steps - 1] = 1.0
    return t


@numba.njit(cache=True)
def segment_length(ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    return math.sqrt(dx * dx + dy * dy)


@numba.njit(cache=True)
def segment_on_mask(mask, ox, oy, res, ax, ay, bx, by, t) -> bool:
    """True if every sample a + (b - a) * t[j] falls on a True cell of ``mask`` (it stops at
    the first miss)."""
    dx, dy = bx - ax, by - ay
    inv = 1.0 / res
    rows, cols = mask.shape
    for j in range(t.shape[0]):
        col = int(math.floor((ax + dx * t[j] - ox) * inv))
        row = int(math.floor((ay + dy * t[j] - oy) * inv))
        if row < 0 or row >= rows or col < 0 or col >= cols or not mask[row, col]:
            return False
    return True


@numba.njit(cache=True)
def _all_on_mask(mask, ox, oy, res, a, b, out) -> None:
    longest = 0.0
    for i in range(a.shape[0]):
        longest = max(longest, segment_length(a[i, 0], a[i, 1], b[i, 0], b[i, 1]))
    t = sample_parameters(longest, res)
    for i in range(a.shape[0]):
        out[i] = segment_on_mask(mask, ox, oy, res, a[i, 0], a[i, 1], b[i, 0], b[i, 1], t)


def build_nav_grid(plan: FloorPlan, config: NavGridConfig | None = None) -> NavGrid:
    """Rasterise a floor plan and compute clearance and the navigable cells for ``config.agent_radius``."""
    config = config or NavGridConfig()
    res = config.resolution
    x0, y0, x1, y1 = plan.bounds
    origin = (x0 - config.padding, y0 - config.padding)
    shape_rc = (
        int(np.ceil((y1 - y0 + 2 * config.padding) / res)),
        int(np.ceil((x1 - x0 + 2 * config.padding) / res)),
    )
    floor = rasterize(plan.free_space, origin, shape_rc, res)
    free, sight = floor.copy(), floor.copy()
    for obstacle in plan.obstacles:
        footprint = _rasterize_local(obstacle.polygon, origin, shape_rc, res)
        free &= ~footprint
        if obstacle.height >= SIGHT_BLOCKING_HEIGHT:
            sight &= ~footprint
    # Distance from a cell centre to the nearest blocked cell centre, less half a cell: the
    # blocked cell's edge.
    clearance = np.maximum(ndimage.distance_transform_edt(free) * res - 0.5 * res, 0.0).astype(np.float32)
    clearance[~free] = 0.0
    navigable = largest_component(clearance >= config.agent_radius)
    return NavGrid(origin, res, floor, sight, free, clearance, navigable, config.agent_radius)


def _rasterize_local(polygon, origin, shape_rc, res) -> np.ndarray:
    """Rasterise a small polygon only over its bounding window of the grid (obstacles are small)."""
    out = np.zeros(shape_rc, dtype=bool)
    bx0, by0, bx1, by1 = polygon.bounds
    c0 = max(int(np.floor((bx0 - origin[0]) / res)) - 1, 0)
    r0 = max(int(np.floor((by0 - origin[1]) / res)) - 1, 0)
    c1 = min(int(np.ceil((bx1 - origin[0]) / res)) + 1, shape_rc[1])
    r1 = min(int(np.ceil((by1 - origin[1]) / res)) + 1, shape_rc[0])
    if r1 <= r0 or c1 <= c0:
        return out
    local_origin = (origin[0] + c0 * res, origin[1] + r0 * res)
    out[r0:r1, c0:c1] = rasterize(polygon, local_origin, (r1 - r0, c1 - c0), res)
    return out
