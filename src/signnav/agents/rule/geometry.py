"""What the rule agent measures from depth and odometry: sign faces (where, which way they face, how they are
mounted), free distances round the agent, where an arrival mark's goal is, and the angle helpers of its
odometry frame."""

from __future__ import annotations

import math

import numpy as np
import skfmm
from scipy import ndimage

from signnav.agents.rule.config import RuleAgentConfig
from signnav.agents.rule.memory import Sighting

# Glyph centres lower than this (m) are on walls, higher than the next one hang (between: see the depth).
WALL_GLYPH_MAX_Z, HANGING_GLYPH_MIN_Z = 1.98, 2.32


def wrap_heading(angle: float) -> float:
    """``angle`` (radians) wrapped into [-pi, pi) (up to rounding)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def rotation_matrix(angle: float) -> np.ndarray:
    """(2, 2) counter-clockwise rotation by ``angle`` (radians)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def rotate_vector(vector: np.ndarray, angle: float) -> np.ndarray:
    """(2,) ``vector`` rotated counter-clockwise by ``angle`` (radians)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


class DepthGeometry:
    """Pixel rays of a depth image of shape (H, W): scans and sign faces in the agent's frame (x ahead,
    y left)."""

    def __init__(self, height: int, width: int, config: RuleAgentConfig) -> None:
        self.config = config
        self.width, self.height = width, height
        self.focal = (width / 2.0) / math.tan(math.radians(config.hfov_deg) / 2.0)
        self.right_slope = (np.arange(width) + 0.5 - width / 2.0) / self.focal
        self.up_slope = (height / 2.0 - (np.arange(height) + 0.5)) / self.focal
        self.rows = np.arange(0, height, 2)
        self._limits: dict[tuple[float, float, int], np.ndarray] = {}

    def scan(self, depth: np.ndarray, low: float = 0.1, high: float = 1.8, every: int = 1) -> np.ndarray:
        """(W / every, 2) nearest obstacle point of every ``every``-th column (between ``low`` and ``high``
        metres above the floor), agent frame; columns with none get a point at the clipping distance."""
        h = self.config.camera_height_m
        if not low < h < high:
            raise ValueError(
                f"a scan's heights must be below and above the camera's ({h} m), got {low} and {high}"
            )
        key = (low, high, every)
        if (
            key not in self._limits
        ):  # a pixel is between the two heights when its depth is below its row's limit
            up = self.up_slope[self.rows]
            with np.errstate(divide="ignore"):
                limit = np.where(up > 0, (high - h) / up, np.where(up < 0, (h - low) / -up, np.inf))
            self._limits[key] = limit.astype(np.float32)[:, None]
        d = depth[self.rows, ::every]
        ahead = np.where(d < self._limits[key], d, np.float32(self.config.max_depth)).min(axis=0)
        return np.stack([ahead, -ahead * self.right_slope[::every]], axis=1)

    def sign_face(self, depth: np.ndarray, box: np.ndarray) -> tuple[np.ndarray, float, str] | None:
        """(centre (2,), facing heading, "wall" or "hanging") of the sign face under a hint box (pixels), in
        the agent's frame, from the depth of the columns inside the box; None when too few are seen."""
        x0, y0, x1, y1 = (float(v) for v in box)
        cols = np.arange(max(0, int(math.floor(x0))), min(self.width, int(math.ceil(x1))))
        cols = cols[(cols + 0.5 > x0) & (cols + 0.5 < x1)]
        if len(cols) == 0:
            cols = np.array([min(self.width - 1, max(0, int(0.5 * (x0 + x1))))])
        r0 = min(self.height - 1, max(0, int(y0)))
        r1 = max(r0 + 1, min(self.height, int(math.ceil(y1))))
        # Something nearer (another sign) may hide part of the glyph, and the box of a glyph seen at a slant
        # holds some of what is behind it: columns off the line that the others make are dropped.
        d = np.median(depth[r0:r1, cols], axis=0).astype(np.float64)
        points = np.stack([d, -d * self.right_slope[cols]], axis=1)
        normal = None
        while len(points) >= 2 and float(np.ptp(points, axis=0).max()) > 1e-3:
            centre = points.mean(axis=0)
            _, _, vt = np.linalg.svd(points - centre)
            normal = np.array([-vt[0, 1], vt[0, 0]])
            off = np.abs((points - centre) @ normal)
            if off.max() < 0.03 or len(points) <= max(2, len(cols) // 2):
                break
            points = np.delete(points, int(np.argmax(off)), axis=0)
        centre = points.mean(axis=0)
        if normal is None:
            normal = -centre / max(float(np.linalg.norm(centre)), 1e-6)
        elif normal @ centre > 0:  # face the camera
            normal = -normal
        return centre, math.atan2(normal[1], normal[0]), self._mount(depth, cols, r0, r1, points)

    def _mount(self, depth, cols, r0, r1, points) -> str:
        """ "wall" or "hanging": by the glyph's height (hanging faces are above head height, wall faces about
        eye level), and where that does not tell, by whether the depth beside the face is at it (a wall) or
        well beyond it (a hanging face keeps 0.45 m from walls)."""
        row = min(self.height - 1, (r0 + r1) // 2)
        height = self.config.camera_height_m + float(points[:, 0].mean() * self.up_slope[row])
        if height < WALL_GLYPH_MAX_Z:
            return "wall"
        if height > HANGING_GLYPH_MIN_Z:
            return "hanging"
        span = max(2, int(math.ceil(0.8 * len(cols))))
        for col in (int(cols[0]) - span, int(cols[-1]) + span):
            if 0 <= col < self.width:
                beside = float(np.median(depth[r0:r1, col]))
                if abs(beside - float(np.median(points[:, 0]))) < 0.25:
                    return "wall"
        return "hanging"


def free_distances(scan: np.ndarray, offsets: np.ndarray, radius: float, limit: float) -> np.ndarray:
    """(K,) how far (m) the agent can go in each direction ``offsets`` (radians from ahead, counter-clockwise)
    before a body of ``radius`` meets a scan point; ``limit`` where nothing is in the way."""
    c, s = np.cos(offsets)[:, None], np.sin(offsets)[:, None]
    along = scan[None, :, 0] * c + scan[None, :, 1] * s
    across = -scan[None, :, 0] * s + scan[None, :, 1] * c
    hit = (np.abs(across) < radius) & (along > 0)
    reach = np.where(hit, along - np.sqrt(np.maximum(radius**2 - across**2, 0.0)), limit)
    return np.clip(reach.min(axis=1), 0.0, limit)


STEP_M = 0.1  # the spacing of the points along a wall mark's normal where arrival_goal looks for the goal


def arrival_goal(
    sign: Sighting, walls: np.ndarray, here: np.ndarray | None, config: RuleAgentConfig
) -> np.ndarray:
    """Where the goal is, in front of an arrival mark (odometry frame): 1.5 m before a hanging one; before a
    wall one, the middle of the stretch of its normal line (within ``wall_goal_range_m``, and not beyond the
    agent at ``here`` unless None) farthest from the walls seen lately (``walls`` (N, 2), NaN rows ignored),
    as goals stand in the middle of their rooms."""
    facing = np.array([math.cos(sign.facing), math.sin(sign.facing)])
    if sign.mount == "hanging":
        return sign.position + config.hanging_goal_m * facing
    low, high = config.wall_goal_range_m
    reach = 2.0 * high  # the line is followed beyond the goals' range, to see whether the room ends there
    if here is not None:
        reach = max(low, min(reach, float(np.linalg.norm(here - sign.position)) - 0.25))
    steps = np.arange(low, reach + 1e-9, STEP_M)
    candidates = sign.position + steps[:, None] * facing
    points = walls[np.isfinite(walls[:, 0])]
    points = points[np.abs(points - sign.position).max(axis=1) < reach + 4.0]
    if len(points) == 0:
        return sign.position + min(float(steps[len(steps) // 2]), high) * facing
    squared = (
        (candidates**2).sum(axis=1)[:, None] + (points**2).sum(axis=1)[None] - 2.0 * candidates @ points.T
    )
    clearance = np.sqrt(np.maximum(squared.min(axis=1), 0.0))
    # Away from the wall the clearance rises to a plateau (as high as the room is wide from the line): the
    # goal is the plateau's middle where a wall ends it (a room), its start where it does not (a corridor).
    # A wall ends it where the clearance falls at least as steeply as it had to rise; a slow fall is the
    # line drifting towards a side wall (a corridor's mark read a few degrees off its normal).
    slope = config.wall_goal_rise * STEP_M
    rising = np.flatnonzero(np.diff(clearance) < slope)
    first = int(rising[0]) if len(rising) else len(clearance) - 1
    level, last = clearance[first], first
    while last + 1 < len(clearance) and abs(clearance[last + 1] - level) <= 0.08:
        last += 1
    closed = (
        last + 1 < len(clearance)
        and clearance[last + 1] < level
        and clearance[last + 1] - clearance[last] <= -slope
    )
    chosen = (first + last) // 2 if closed else first
    return sign.position + min(float(steps[chosen]), high) * facing


DETOUR_CELL_M = 0.1  # the cell of the small grid a detour is planned on
DETOUR_MARGIN_M = 3.0  # the grid reaches this far beyond the agent and its goal


def detour_point(
    obstacles: np.ndarray, here: np.ndarray, goal: np.ndarray, radius: float, reach: float = 1.5
) -> np.ndarray | None:
    """A point about ``reach`` m along the shortest way from ``here`` to ``goal`` (odometry frame) that keeps
    ``radius`` from the obstacle points seen (``obstacles`` (N, 2), NaN rows ignored): the way round what
    stands between them. None when the obstacles leave no way within a few metres of the two."""
    cell = DETOUR_CELL_M
    lo = np.minimum(here, goal) - DETOUR_MARGIN_M
    shape = tuple(np.ceil((np.maximum(here, goal) + DETOUR_MARGIN_M - lo) / cell).astype(int) + 1)
    points = obstacles[np.isfinite(obstacles[:, 0])]
    cells = np.round((points - lo) / cell).astype(int)
    cells = cells[(cells >= 0).all(axis=1) & (cells < shape).all(axis=1)]
    occupied = np.zeros(shape, dtype=bool)
    occupied[cells[:, 0], cells[:, 1]] = True
    blocked = ndimage.distance_transform_edt(~occupied) * cell < radius
    start, end = (tuple(np.round((p - lo) / cell).astype(int)) for p in (here, goal))
    if start == end:
        return goal.copy()
    for i, j in (start, end):  # the agent stands there, and the goal is kept clear of walls by the signage
        blocked[i - 1 : i + 2, j - 1 : j + 2] = False
    phi = np.ones(shape)
    phi[end] = -1.0
    distance = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=cell)
    if np.ma.is_masked(distance[start]):
        return None
    field = np.ma.filled(distance, np.inf)
    at, walked = np.array(start), 0.0
    moves = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if i or j])
    while walked < reach and tuple(at) != end:
        nxt = at + moves
        inside = (nxt >= 0).all(axis=1) & (nxt < shape).all(axis=1)
        nxt = nxt[inside]
        best = nxt[int(np.argmin(field[nxt[:, 0], nxt[:, 1]]))]
        if field[tuple(best)] >= field[tuple(at)]:
            break
        walked += cell * float(np.linalg.norm(best - at))
        at = best
    return lo + at * cell
