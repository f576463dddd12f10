"""Episode metrics of SignNav (the paper's section V.A and Table II), as pure functions over numpy arrays.

Paths are (N, 2) or (N, 3) arrays of positions in metres, world frame, in the order the agent visited them;
a path and the reference or goal it is compared with must have the same number of coordinates. Pass agent
paths through :func:`clean_path` first, so that turns and blocked moves (which leave the position as it was)
add no points.

- SR: :func:`success`; OSR: :func:`oracle_success`; SPL (Anderson et al. 2018): :func:`spl`.
- NDTW and SDTW (Ilharco et al. 2019, "General Evaluation for Instruction Conditioned Navigation using
  Dynamic Time Warping"), with exact DTW: :func:`dtw`, :func:`ndtw`, :func:`sdtw`.
- PL: :func:`path_length`; NE: :func:`navigation_error`; the trajectory RMSE of Table II:
  :func:`trajectory_error`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.spatial.distance import cdist

__all__ = [
    "clean_path",
    "distance_to_polyline",
    "dtw",
    "navigation_error",
    "ndtw",
    "oracle_success",
    "path_length",
    "sdtw",
    "spl",
    "success",
    "trajectory_error",
]


def clean_path(positions: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    """The positions less consecutive repeats: a point within ``tolerance`` metres of the one before it is
    dropped.

    Turns and moves blocked by a wall leave the agent where it was; they add no point to the path.
    Returns a new (K, D) array, K >= 1, whose first point is the first position.
    """
    points = _points("positions", positions)
    if tolerance < 0:
        raise ValueError(f"clean_path tolerance must be >= 0, got {tolerance}")
    moved = np.linalg.norm(np.diff(points, axis=0), axis=1) > tolerance
    return points[np.concatenate([[True], moved])].copy()


def path_length(path: np.ndarray) -> float:
    """Sum of the segment lengths of ``path`` (N, 2) or (N, 3), metres; 0 for a single point."""
    points = _points("path", path)
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def success(
    stopped: bool, final_position: np.ndarray, goal_position: np.ndarray, radius: float = 1.0
) -> bool:
    """SR for one episode: the agent called STOP within ``radius`` metres (Euclidean) of the goal point."""
    final, goal = _point("final_position", final_position), _point("goal_position", goal_position)
    _same_dims(("final_position", final), ("goal_position", goal))
    _positive("radius", radius)
    return bool(stopped) and float(np.linalg.norm(final - goal)) <= radius


def oracle_success(path: np.ndarray, goal_position: np.ndarray, radius: float = 1.0) -> bool:
    """OSR for one episode: some point of ``path`` came within ``radius`` metres (Euclidean) of the goal."""
    points, goal = _points("path", path), _point("goal_position", goal_position)
    _same_dims(("path", points), ("goal_position", goal))
    _positive("radius", radius)
    return bool((np.linalg.norm(points - goal, axis=1) <= radius).any())


def navigation_error(final_position: np.ndarray, distance_to_goal: Callable[[np.ndarray], float]) -> float:
    """NE for one episode: the geodesic distance (m) from where the agent stopped to the goal.

    ``distance_to_goal`` maps a position to its geodesic distance to the episode's goal, e.g.
    ``signnav.sim.oracle.Oracle.distance_to_goal`` or ``lambda xy: field_value(grid, field, xy)``; it is
    called once on ``final_position``. The result is ``inf`` where the goal cannot be reached from there.
    """
    final = _point("final_position", final_position)
    value = float(distance_to_goal(final))
    if math.isnan(value) or value < 0:
        raise ValueError(f"distance_to_goal returned {value}; a distance must be >= 0 (or inf)")
    return value


def spl(succeeded: bool, geodesic_distance: float, path_length: float) -> float:
    """SPL for one episode (Anderson et al. 2018): ``S * l / max(p, l)``.

    ``l`` is the geodesic distance from start to goal and ``p`` the length of the agent's path, metres.
    A successful episode whose start already lies on the goal (``l = p = 0``) scores 1.
    """
    for name, value in (("geodesic_distance", geodesic_distance), ("path_length", path_length)):
        if not math.isfinite(value) or value < 0:
            raise ValueError(f"spl {name} must be finite and >= 0, got {value}")
    if not succeeded:
        return 0.0
    longest = max(path_length, geodesic_distance)
    return 1.0 if longest == 0 else geodesic_distance / longest


def dtw(path: np.ndarray, reference: np.ndarray) -> float:
    """Exact dynamic time warping cost between two paths, with the Euclidean distance between points as cost.

    ``D(i, j) = d(p_i, r_j) + min(D(i-1, j), D(i, j-1), D(i-1, j-1))``, ``D(0, 0) = d(p_0, r_0)``; the result
    is ``D(N-1, M-1)``, metres. Runs in O(N * M) time: one numpy pass per point of the shorter path.
    """
    a, b = _points("path", path), _points("reference", reference)
    _same_dims(("path", a), ("reference", b))
    if len(a) > len(b):  # DTW is symmetric; loop over the shorter one
        a, b = b, a
    cost = cdist(a, b)
    prefixes = np.cumsum(cost, axis=1)
    row = prefixes[0]
    diagonal = np.empty_like(row)
    for c, prefix in zip(cost[1:], prefixes[1:], strict=True):
        # From the row above, D(i-1, j) or D(i-1, j-1): t_j = c_j + min(those). Then the moves along the row,
        # D(i, j) = min(t_j, c_j + D(i, j-1)), unrolled: D(i, j) = C_j + min_{k <= j}(t_k - C_k),
        # C = cumsum(c).
        diagonal[0], diagonal[1:] = np.inf, row[:-1]
        above = c + np.minimum(row, diagonal)
        row = prefix + np.minimum.accumulate(above - prefix)
    return float(row[-1])


def ndtw(path: np.ndarray, reference: np.ndarray, threshold: float = 1.0) -> float:
    """Normalised DTW (Ilharco et al. 2019): ``exp(-DTW(path, reference) / (|R| * threshold))``.

    As in the paper, the DTW cost is normalised by ``|R|``, the number of points of the reference path (not
    its length), times the success threshold ``threshold`` (metres; the paper's 1 m goal radius). In (0, 1];
    1 only for a path that matches the reference point for point (repeats aside).
    """
    _positive("threshold", threshold)
    reference = _points("reference", reference)
    return float(math.exp(-dtw(path, reference) / (len(reference) * threshold)))


def sdtw(path: np.ndarray, reference: np.ndarray, succeeded: bool, threshold: float = 1.0) -> float:
    """Success-weighted NDTW (Ilharco et al. 2019): :func:`ndtw` for a successful episode, 0 otherwise."""
    value = ndtw(path, reference, threshold)  # validates the inputs even when the episode failed
    return value if succeeded else 0.0


def trajectory_error(path: np.ndarray, reference: np.ndarray) -> float:
    """The trajectory RMSE of Table II: root mean square, over the points of ``path``, of each point's
    distance (m) to the reference path taken as a polyline (point-to-segment distance, minimised over its
    segments).

    A single-point reference is a point; every agent point counts once, so clean the path first.
    """
    distance = distance_to_polyline(path, reference)
    return float(np.sqrt(np.mean(distance**2)))


def distance_to_polyline(points: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(N,) the distance (m) of each of ``points`` (N, D) to ``reference`` (M, D) taken as a polyline (the
    nearest point of its segments; a single-point reference is a point)."""
    points, ref = _points("path", points), _points("reference", reference)
    _same_dims(("path", points), ("reference", ref))
    if len(ref) == 1:
        return np.linalg.norm(points - ref[0], axis=1)
    start, seg = ref[:-1], np.diff(ref, axis=0)
    seg_len2 = (seg**2).sum(axis=1)
    rel = points[:, None, :] - start[None, :, :]  # (N, M-1, D)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(seg_len2 > 0, (rel * seg[None]).sum(axis=2) / seg_len2, 0.0)
    nearest = start[None] + np.clip(t, 0.0, 1.0)[..., None] * seg[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)


def _points(name: str, array: np.ndarray) -> np.ndarray:
    points = np.asarray(array, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (N, 2) or (N, 3), got {points.shape}")
    if len(points) == 0:
        raise ValueError(f"{name} is empty; it needs at least one point")
    if not np.isfinite(points).all():
        raise ValueError(f"{name} has non-finite coordinates")
    return points


def _point(name: str, array: np.ndarray) -> np.ndarray:
    point = np.asarray(array, dtype=np.float64)
    if point.shape not in ((2,), (3,)):
        raise ValueError(f"{name} must have shape (2,) or (3,), got {point.shape}")
    if not np.isfinite(point).all():
        raise ValueError(f"{name} has non-finite coordinates")
    return point


def _same_dims(*named: tuple[str, np.ndarray]) -> None:
    dims = {name: array.shape[-1] for name, array in named}
    if len(set(dims.values())) > 1:
        raise ValueError(
            f"coordinates differ in number: {', '.join(f'{k} has {v}' for k, v in dims.items())}"
        )


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number of metres, got {value}")
