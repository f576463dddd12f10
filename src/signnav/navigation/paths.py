"""Shortest paths, geodesic distance fields and smoothed reference paths.

- ``geodesic_field``: distance (m) from every navigable cell to a goal, by the fast marching method
  (scikit-fmm), so that it is nearly free of the grid's direction bias.
- ``PathPlanner``: Dijkstra on the waypoint graph from any point to any point, then string-pulling and spline
  smoothing that keeps the agent's clearance, resampled at exactly 0.25 m steps (the last one shorter, ending
  at the goal): the reference path of an episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import skfmm
from scipy import interpolate, sparse
from scipy.sparse import csgraph

from signnav.geometry import polyline_length, resample_polyline
from signnav.navigation.graph import WaypointGraph
from signnav.navigation.grid import NavGrid, sample_parameters, segment_length, segment_on_mask


def geodesic_field(grid: NavGrid, goal: np.ndarray) -> np.ndarray:
    """Geodesic distance (m) from each grid cell centre to ``goal`` through navigable cells.

    Returns a float32 (rows, cols) array; non-navigable or unreachable cells are ``inf``. Raises ValueError if
    the goal is not on a navigable cell.
    """
    goal = np.asarray(goal, dtype=np.float64)
    if not grid.is_navigable(goal):
        raise ValueError(f"goal {goal.tolist()} is not navigable")
    rows, cols = grid.shape
    xs = grid.origin[0] + (np.arange(cols) + 0.5) * grid.resolution
    ys = grid.origin[1] + (np.arange(rows) + 0.5) * grid.resolution
    radius = grid.resolution
    phi = np.hypot(xs[None, :] - goal[0], ys[:, None] - goal[1]) - radius
    blocked = ~grid.navigable
    field = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=grid.resolution)
    out = (np.ma.getdata(field) + radius).astype(np.float32)
    out[np.ma.getmaskarray(field) | blocked] = np.inf
    return out


def field_value(grid: NavGrid, field: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Geodesic distance at world points (..., 2), from the nearest cell (inf off the navigable space)."""
    return grid.sample(field, xy, outside=np.inf)


@dataclass(frozen=True)
class SmoothingConfig:
    """How graph paths become reference paths.

    Attributes:
        spacing: distance between consecutive points of the reference path, metres: exactly this, but for the
            last step, which is shorter (or as long) and ends at the goal.
        comfort: extra clearance (m) beyond the agent radius that string-pulling keeps where it can, so that
            paths do not shave corners as a robot would not.
        smoothing: spline smoothing factor per point (m^2); larger is smoother. Lowered until clearance holds.
    """

    spacing: float = 0.25
    comfort: float = 0.3
    smoothing: float = 0.02

    def __post_init__(self) -> None:
        if not 0.05 <= self.spacing <= 2.0:
            raise ValueError(f"SmoothingConfig.spacing must be in [0.05, 2] m, got {self.spacing}")
        if self.comfort < 0:
            raise ValueError(f"SmoothingConfig.comfort must be >= 0 m, got {self.comfort}")
        if self.smoothing < 0:
            raise ValueError(f"SmoothingConfig.smoothing must be >= 0, got {self.smoothing}")


class PathPlanner:
    """Shortest and smoothed paths on one scene's waypoint graph. Caches one Dijkstra tree per goal."""

    def __init__(self, grid: NavGrid, graph: WaypointGraph, config: SmoothingConfig | None = None) -> None:
        self.grid = grid
        self.graph = graph
        self.config = config or SmoothingConfig()
        self._trees: dict[tuple[float, float], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def graph_path(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """Polyline start -> graph nodes -> goal of least length, or None if no path exists."""
        start, goal = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
        if self.grid.segment_clear(start, goal):
            return np.stack([start, goal])
        dist, pred, _ = self._tree(goal)
        near, link = self._links(start)
        if len(near) == 0:
            return None
        total = link + dist[near]
        best = int(np.argmin(total))
        if not np.isfinite(total[best]):
            return None
        node = int(near[best])
        points = [start]
        while node >= 0:
            points.append(self.graph.nodes[node])
            node = int(pred[node])
        points.append(goal)
        return np.array(points)

    def reference_path(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """The smoothed shortest path from ``start`` to ``goal``, points ``config.spacing`` apart, or None."""
        raw = self.graph_path(start, goal)
        if raw is None:
            return None
        pulled = self.string_pull(raw)
        return self.smooth(pulled)

    def string_pull(self, path: np.ndarray) -> np.ndarray:
        """Drop waypoints that a straight line can skip, keeping ``comfort`` clearance from walls.

        Where no shortcut keeps that much (a door, a narrow passage), a shortcut that keeps a tenth of a
        metre is taken instead, so that paths through doors do not detour to the corridor's middle line.
        """
        margins = (
            self.grid.agent_radius + self.config.comfort,
            self.grid.agent_radius + min(0.1, self.config.comfort),
        )
        path = np.ascontiguousarray(path, dtype=np.float64)
        masks = [self.grid.clearance_mask(margin) for margin in margins]
        return path[_pull(path, masks[0], masks[1], *self.grid.frame())]

    def smooth(self, path: np.ndarray) -> np.ndarray:
        """Spline-smooth a polyline and resample it in steps of exactly ``config.spacing`` (see
        :func:`even_steps`); the smoothing is lowered until clearance holds.

        Falls back to the polyline itself, so resampled, if no spline keeps the agent's clearance.
        """
        spacing = self.config.spacing
        dense = resample_polyline(path, spacing)  # what the spline is fitted to
        if len(dense) < 4:
            return even_steps(path, spacing)
        s = self.config.smoothing * len(dense)
        weights = np.ones(len(dense))
        weights[[0, -1]] = 100.0  # pin the start and the goal
        for _ in range(4):
            candidate = _fit_spline(dense, weights, s, spacing)
            if candidate is not None and self.path_clear(candidate):
                return candidate
            s *= 0.2
        return even_steps(path, spacing)

    def path_clear(self, path: np.ndarray) -> bool:
        """True if every segment of ``path`` stays navigable (clearance >= agent radius)."""
        return bool(self.grid.segments_clear(path[:-1], path[1:]).all()) if len(path) > 1 else True

    def _tree(self, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = (round(float(goal[0]), 4), round(float(goal[1]), 4))
        if key not in self._trees:
            near, link = self._links(goal)
            n = len(self.graph.nodes)
            base = self.graph.matrix.tocoo()
            link = np.maximum(link, 1e-6)
            matrix = sparse.coo_matrix(
                (
                    np.concatenate([base.data, link, link]),
                    (
                        np.concatenate([base.row, np.full(len(near), n), near]),
                        np.concatenate([base.col, near, np.full(len(near), n)]),
                    ),
                ),
                shape=(n + 1, n + 1),
            )
            dist, pred = csgraph.dijkstra(matrix.tocsr(), directed=False, indices=n, return_predecessors=True)
            pred = np.where(pred == n, -1, pred)  # the virtual goal node ends the walk
            self._trees[key] = (dist[:n], pred[:n], near)
        return self._trees[key]

    def _links(self, point: np.ndarray, k: int = 12) -> tuple[np.ndarray, np.ndarray]:
        """Graph nodes that ``point`` sees in a straight navigable line, and their distances."""
        k = min(k, len(self.graph.nodes))
        dist, idx = self.graph.tree.query(point, k=k)
        dist, idx = np.atleast_1d(dist), np.atleast_1d(idx)
        ok = self.grid.segments_clear(np.repeat(point[None], len(idx), axis=0), self.graph.nodes[idx])
        if not ok.any():  # a point in a tight spot: look further
            dist, idx = self.graph.tree.query(point, k=min(64, len(self.graph.nodes)))
            ok = self.grid.segments_clear(np.repeat(point[None], len(idx), axis=0), self.graph.nodes[idx])
        return idx[ok], dist[ok]


def _fit_spline(points: np.ndarray, weights: np.ndarray, s: float, spacing: float) -> np.ndarray | None:
    try:
        tck, _ = interpolate.splprep([points[:, 0], points[:, 1]], w=weights, s=s, k=3)
    except (ValueError, TypeError):
        return None
    knots, (cx, cy), degree = tck
    fine = _spline_points(
        knots, np.asarray(cx), np.asarray(cy), degree, np.linspace(0.0, 1.0, 8 * len(points))
    )
    fine[0], fine[-1] = points[0], points[-1]
    if not np.isfinite(fine).all() or polyline_length(fine) > 1.5 * polyline_length(points):
        return None
    return even_steps(fine, spacing)


def even_steps(points: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a polyline (N, 2), from its first point, each exactly ``spacing`` metres from the one
    before, and its last point at the end, at most ``spacing`` from the one before it.

    Each point is where the polyline, walked from the point before, first leaves the circle of radius
    ``spacing`` round it: so the resampled path's steps are ``spacing`` long (to rounding, about 1e-15 m) and
    its points lie on the polyline. A polyline shorter than ``spacing`` gives its two ends (one point if it
    has no length).
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0:
        raise ValueError(f"even_steps needs an (N, 2) polyline with N >= 1, got shape {points.shape}")
    if not spacing > 0:
        raise ValueError(f"even_steps needs a positive spacing, got {spacing}")
    return _even_steps(points, float(spacing))


@numba.njit(cache=True)
def _even_steps(points, spacing) -> np.ndarray:
    n = points.shape[0]
    length = 0.0
    for i in range(n - 1):
        length += segment_length(points[i, 0], points[i, 1], points[i + 1, 0], points[i + 1, 1])
    out = np.empty((int(length / spacing) + 3, 2))  # each step walks at least ``spacing`` of the polyline
    cx, cy = points[0, 0], points[0, 1]  # the last point put out
    out[0, 0], out[0, 1] = cx, cy
    count = 1
    ax, ay = cx, cy  # where the walk is: on segment j, inside the circle round the last point
    limit = spacing * spacing
    j = 0
    while j < n - 1:
        bx, by = points[j + 1, 0], points[j + 1, 1]
        if (bx - cx) ** 2 + (by - cy) ** 2 < limit:
            ax, ay = bx, by
            j += 1
            continue
        # From a, inside the circle, to b, not inside: the segment crosses it once, at the larger root t of
        # |a + t (b - a) - c|^2 = spacing^2.
        dx, dy = bx - ax, by - ay
        fx, fy = ax - cx, ay - cy
        qa = dx * dx + dy * dy
        qb = 2.0 * (fx * dx + fy * dy)
        qc = fx * fx + fy * fy - limit
        t = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
        t = min(max(t, 0.0), 1.0)
        cx, cy = ax + t * dx, ay + t * dy
        out[count, 0], out[count, 1] = cx, cy
        count += 1
        ax, ay = cx, cy
    ex, ey = points[n - 1, 0], points[n - 1, 1]
    if (ex - cx) ** 2 + (ey - cy) ** 2 > 1e-18:
        out[count, 0], out[count, 1] = ex, ey
        count += 1
    else:  # the last step ended on the end (within a nanometre): end it there exactly
        out[count - 1, 0], out[count - 1, 1] = ex, ey
    return out[:count].copy()


@numba.njit(cache=True)
def _pull(path, comfortable, tight, ox, oy, res) -> np.ndarray:
    """Indices of the waypoints that string-pulling keeps (see :meth:`PathPlanner.string_pull`): from each
    kept waypoint, the farthest one after it in a straight line clear on ``comfortable``, else on ``tight``,
    else the next. Each waypoint's segments to those after it are one batch of
    :meth:`~signnav.navigation.grid.NavGrid.segments_clear`, looked at from the far end."""
    n = path.shape[0]
    kept = [0]
    i = 0
    while i < n - 1:
        longest = 0.0
        for j in range(i + 1, n):
            longest = max(longest, segment_length(path[i, 0], path[i, 1], path[j, 0], path[j, 1]))
        t = sample_parameters(longest, res)
        step = 1
        for mask in (comfortable, tight):
            found = False
            for j in range(n - 1, i + 1, -1):  # a shortcut skips at least one waypoint
                if segment_on_mask(mask, ox, oy, res, path[i, 0], path[i, 1], path[j, 0], path[j, 1], t):
                    step, found = j - i, True
                    break
            if found:
                break
        i += step
        kept.append(i)
    return np.array(kept)


@numba.njit(cache=True)
def _spline_points(knots, cx, cy, degree, u) -> np.ndarray:
    """(len(u), 2) points of the parametric B-spline (knots, (cx, cy), degree) at parameters ``u`` (sorted).

    What ``scipy.interpolate.splev`` returns, to the bit: FITPACK's splev and fpbspl (the Cox-de Boor
    recursion), in their order of operations, with the basis at each parameter shared by x and y. Compiled,
    it takes a fraction of the time of two calls to FITPACK, which long reference paths make often.
    """
    n = knots.shape[0]
    k1 = degree + 1
    nk1 = n - k1
    out = np.empty((u.shape[0], 2))
    h = np.empty(k1)
    hh = np.empty(k1)
    # FITPACK's 1-based knot interval l: knots[l - 1] <= arg < knots[l], with k1 <= l <= nk1.
    interval = k1
    for i in range(u.shape[0]):
        arg = u[i]
        while arg < knots[interval - 1] and interval > k1:
            interval -= 1
        while arg >= knots[interval] and interval < nk1:
            interval += 1
        h[0] = 1.0
        for j in range(1, degree + 1):
            hh[:j] = h[:j]
            h[0] = 0.0
            for q in range(1, j + 1):
                right = knots[interval + q - 1]
                left = knots[interval + q - j - 1]
                if right != left:
                    f = hh[q - 1] / (right - left)
                    h[q - 1] = h[q - 1] + f * (right - arg)
                    h[q] = f * (arg - left)
                else:
                    h[q] = 0.0
        x = 0.0
        y = 0.0
        for j in range(k1):
            x = x + cx[interval - k1 + j] * h[j]
            y = y + cy[interval - k1 + j] * h[j]
        out[i, 0] = x
        out[i, 1] = y
    return out
