"""Which arrow a path takes at a decision point: the turn of the smoothed path, relative to the approach.

A walker comes into decision point ``d`` by branch ``i``, so along heading ``h_in = d.approaches[i] + pi``,
the heading a sign face turned towards that approach is read with. The path's turn is the heading from the
decision point's centre to where the path leaves the decision area, relative to ``h_in``: the curvature of
the path integrated over the decision area. Its angle picks the class.
"""

from __future__ import annotations

import math

import numpy as np

from signnav.geometry import heading_of, wrap_angle

# Upper bounds (degrees) of |turn| for each class; turns beyond the last are "back".
STRAIGHT_MAX_DEG = 30.0
DIAGONAL_MAX_DEG = 65.0
TURN_MAX_DEG = 150.0
# Where a path does not reach the decision area, its turn is read from the way it sets off:
# this far along (m).
SET_OFF_M = 2.0
# A path that leaves the area leaves by the branch whose heading is nearest its own, within this angle
# (degrees): 180, always the nearest, so that two paths out through one opening read the same arrow.
BRANCH_SNAP_DEG = 180.0
# Order of rows on a face, top to bottom, as real wayfinding signs list them.
ROW_ORDER = ("straight", "straight_left", "left", "straight_right", "right", "back", "arrival")


def arrow_class(turn: float) -> str:
    """Arrow class of a turn angle (radians, counter-clockwise positive, so positive turns
    are to the left)."""
    turn = float(wrap_angle(turn))
    degrees = math.degrees(abs(turn))
    side = "left" if turn > 0 else "right"
    if degrees <= STRAIGHT_MAX_DEG:
        return "straight"
    if degrees <= DIAGONAL_MAX_DEG:
        return f"straight_{side}"
    if degrees <= TURN_MAX_DEG:
        return side
    return "back"


def inside_area(path: np.ndarray, centre: np.ndarray, radius: float, grid=None) -> np.ndarray:
    """(N,) bool: points of ``path`` in the decision area, within ``radius`` of the centre and, when a
    :class:`~signnav.navigation.grid.NavGrid` is given, with no wall between them and the centre."""
    path = np.asarray(path, dtype=np.float64)[:, :2]
    inside = np.linalg.norm(path - centre, axis=1) <= radius
    if grid is not None and inside.any():
        inside[inside] = grid.wall_line_of_sight(np.asarray(centre, dtype=np.float64), path[inside])
    return inside


def path_turn(
    path: np.ndarray,
    centre: np.ndarray,
    radius: float,
    heading_in: float,
    exit_margin: float = 1.0,
    grid=None,
    unreached: float | None = None,
    branches: tuple[float, ...] | None = None,
) -> float:
    """Turn (radians) that ``path`` takes at a decision point of ``centre`` and ``radius``, arriving along
    ``heading_in``.

    If the path enters the decision area, the turn is measured to the first point after it that is
    ``exit_margin`` beyond the area; if the goal lies within that, to the goal. If the path never enters it
    (the way turns off before the decision point, or back), to the point ``SET_OFF_M`` along the path:
    arrows are read from starts just outside the area, so that is the way the walker sets off.
    ``unreached``, if given, is the turn to report instead (pi at a corner, where the only other way is
    back). With ``branches`` (the decision point's approach headings), a path that leaves by a branch turns
    by that branch's heading, as a sign's arrow points along the way out, not along the path's exact line
    through the junction.
    """
    path = np.asarray(path, dtype=np.float64)[:, :2]
    centre = np.asarray(centre, dtype=np.float64)
    d = np.linalg.norm(path - centre, axis=1)
    inside = np.flatnonzero(inside_area(path, centre, radius, grid))
    if len(inside) == 0 and unreached is not None:
        return float(unreached)
    if len(inside) == 0:
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        target = path[min(int(np.searchsorted(arc, SET_OFF_M)), len(path) - 1)]
        return float(wrap_angle(heading_of(target - path[0]) - heading_in))
    after = np.flatnonzero((np.arange(len(path)) > inside[0]) & (d >= radius + exit_margin))
    target = path[after[0]] if len(after) else path[-1]
    if np.linalg.norm(target - centre) < 0.3:  # the goal is at the centre: keep going straight on
        return 0.0
    out = heading_of(target - centre)
    if branches and len(after):  # it leaves the area (the goal is not inside): by which branch?
        gaps = [abs(float(wrap_angle(out - b))) for b in branches]
        if min(gaps) <= math.radians(BRANCH_SNAP_DEG):
            out = float(branches[int(np.argmin(gaps))])
    return float(wrap_angle(out - heading_in))


def entry_index(path: np.ndarray, centre: np.ndarray, radius: float, grid=None) -> int | None:
    """Index of the first point of ``path`` inside the decision area, or None if it never enters."""
    inside = np.flatnonzero(inside_area(path, centre, radius, grid))
    return int(inside[0]) if len(inside) else None


def approach_of(
    path: np.ndarray, entry: int, centre: np.ndarray, approaches: tuple[float, ...], radius: float
) -> int | None:
    """Index of the approach branch by which ``path`` comes into the decision area, or None if unclear.

    The branch is the one whose heading is nearest the heading from the centre to the last point of the path
    before it enters the area (``entry`` is the index of the first point inside).
    """
    path = np.asarray(path)[:, :2]
    if entry < 1:
        return None
    heading = heading_of(path[entry - 1] - centre)
    gaps = [abs(float(wrap_angle(heading - a))) for a in approaches]
    best = int(np.argmin(gaps))
    return best if gaps[best] <= math.radians(60.0) else None


def exit_branch(
    path: np.ndarray, entry: int, centre: np.ndarray, radius: float, approaches: tuple[float, ...]
) -> int | None:
    """Index of the branch by which ``path`` leaves the decision area after ``entry``, or None if it ends
    inside (its goal is there) or leaves where no branch is."""
    path = np.asarray(path)[:, :2]
    d = np.linalg.norm(path - centre, axis=1)
    after = np.flatnonzero((np.arange(len(path)) > entry) & (d >= radius + 1.0))
    if len(after) == 0:
        return None
    heading = heading_of(path[after[0]] - centre)
    gaps = [abs(float(wrap_angle(heading - a))) for a in approaches]
    best = int(np.argmin(gaps))
    return best if gaps[best] <= math.radians(BRANCH_SNAP_DEG) else None
