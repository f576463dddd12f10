"""The agent's body: a cylinder that moves by the discrete actions of VLN-CE and slides along walls.

A forward move that would bring the agent's centre off the navigable cells (closer to a wall or obstacle than
its radius) is cut to its navigable part and the rest slides along the wall: the blocked motion loses its
component along the wall's normal (from the clearance field's gradient). The centre never leaves the
navigable cells, which are checked every half cell along a move, so the agent never passes through a wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from signnav.geometry import FORWARD_STEP_M, TURN_ANGLE, Action, Pose2, heading_vector, wrap_angle
from signnav.navigation.grid import NavGrid


@dataclass(frozen=True)
class MotionConfig:
    """How actions move the agent.

    Attributes:
        forward_step: metres per MOVE_FORWARD.
        turn_angle: radians per TURN_LEFT / TURN_RIGHT.
        slide: slide along walls (True) or stop short at them (False).
        forward_noise: standard deviation of a forward move's length, as a fraction of the step (0: none).
        turn_noise: standard deviation of a turn, as a fraction of the turn angle (0: none).
    """

    forward_step: float = FORWARD_STEP_M
    turn_angle: float = TURN_ANGLE
    slide: bool = True
    forward_noise: float = 0.0
    turn_noise: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.forward_step <= 2.0:
            raise ValueError(f"MotionConfig.forward_step must be in (0, 2] m, got {self.forward_step}")
        if not 0.0 < self.turn_angle <= math.pi:
            raise ValueError(f"MotionConfig.turn_angle must be in (0, pi], got {self.turn_angle}")
        if self.forward_noise < 0 or self.turn_noise < 0:
            raise ValueError("MotionConfig.forward_noise and turn_noise must be >= 0")


class MotionGrid(NamedTuple):
    """A :class:`~signnav.navigation.grid.NavGrid` as the compiled motion code takes it (:func:`motion_grid`).

    Attributes:
        navigable: (rows, cols) bool, where the agent's centre may be.
        clearance: (rows, cols) float64, metres from each cell centre to the nearest blocked space.
        origin_x, origin_y: world position of the lower-left corner of cell (0, 0).
        resolution: cell size, metres.
    """

    navigable: np.ndarray
    clearance: np.ndarray
    origin_x: float
    origin_y: float
    resolution: float


@dataclass(frozen=True)
class StepResult:
    """Where an action left the agent, and whether a wall stopped or deflected it."""

    pose: Pose2
    collided: bool


def step(
    grid: NavGrid,
    pose: Pose2,
    action: int,
    config: MotionConfig | None = None,
    rng: np.random.Generator | None = None,
) -> StepResult:
    """Apply one action. STOP leaves the pose as it is. ``rng`` draws the actuation noise, if any is set."""
    config = config or MotionConfig()
    action = Action(int(action))
    if action == Action.STOP:
        return StepResult(pose, False)
    if action in (Action.TURN_LEFT, Action.TURN_RIGHT):
        angle = config.turn_angle * (1.0 if action == Action.TURN_LEFT else -1.0)
        if config.turn_noise and rng is not None:
            angle *= 1.0 + config.turn_noise * float(rng.standard_normal())
        return StepResult(Pose2(pose.x, pose.y, float(wrap_angle(pose.heading + angle))), False)
    length = config.forward_step
    if config.forward_noise and rng is not None:
        length = max(0.0, length * (1.0 + config.forward_noise * float(rng.standard_normal())))
    start = pose.position
    end, collided = move(grid, start, heading_vector(pose.heading) * length, config.slide)
    return StepResult(Pose2(float(end[0]), float(end[1]), pose.heading), collided)


def move(grid: NavGrid, start: np.ndarray, motion: np.ndarray, slide: bool = True) -> tuple[np.ndarray, bool]:
    """Move from ``start`` by ``motion`` (metres) as far as the navigable cells allow, sliding if asked.

    Returns the end point and whether the motion was cut short or deflected.
    """
    start = np.asarray(start, dtype=np.float64)
    motion = np.asarray(motion, dtype=np.float64)
    ends, collided = move_many(grid, start, motion[None], slide)
    return ends[0], bool(collided[0])


def move_many(
    grid: NavGrid, start: np.ndarray, motions: np.ndarray, slide: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`move` from one start by each of ``motions`` (N, 2): end points (N, 2) and collisions (N,)."""
    motions = np.ascontiguousarray(motions, dtype=np.float64).reshape(-1, 2)
    ends = np.empty_like(motions)
    collided = np.empty(len(motions), dtype=np.bool_)
    move_kernel(motion_grid(grid), float(start[0]), float(start[1]), motions, bool(slide), ends, collided)
    return ends, collided


def segment_navigable(grid: NavGrid, a: np.ndarray, b: np.ndarray) -> bool:
    """True if every sample (half a cell apart) of segment a-b is navigable, as ``grid.segment_clear``."""
    motion = motion_grid(grid)
    return free_part(motion, float(a[0]), float(a[1]), float(b[0] - a[0]), float(b[1] - a[1])) >= 1.0


def sample_layer(grid: NavGrid, layer: np.ndarray, xy: np.ndarray, outside: float) -> np.ndarray:
    """Nearest-cell values of a float (rows, cols) layer at points (N, 2), as ``grid.sample``, compiled."""
    xy = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
    out = np.empty(len(xy))
    _sample_kernel(motion_grid(grid), layer, xy, float(outside), out)
    return out


@numba.njit(cache=True)
def _sample_kernel(grid, layer, xy, outside, out) -> None:
    res = grid.resolution
    for k in range(xy.shape[0]):
        col = int(math.floor((xy[k, 0] - grid.origin_x) / res))
        row = int(math.floor((xy[k, 1] - grid.origin_y) / res))
        if row < 0 or col < 0 or row >= layer.shape[0] or col >= layer.shape[1]:
            out[k] = outside
        else:
            out[k] = layer[row, col]


def motion_grid(grid: NavGrid) -> MotionGrid:
    """The grid as the compiled motion code takes it, with contiguous arrays (made once, cached on it)."""
    cached = grid.__dict__.get("_motion_grid")
    if cached is None:
        cached = MotionGrid(
            np.ascontiguousarray(grid.navigable, dtype=np.bool_),
            np.ascontiguousarray(grid.clearance, dtype=np.float64),
            float(grid.origin[0]),
            float(grid.origin[1]),
            float(grid.resolution),
        )
        grid.__dict__["_motion_grid"] = cached
    return cached


@numba.njit(cache=True)
def _navigable_at(grid, x, y) -> bool:
    navigable = grid.navigable
    col = int(math.floor((x - grid.origin_x) / grid.resolution))
    row = int(math.floor((y - grid.origin_y) / grid.resolution))
    if row < 0 or col < 0 or row >= navigable.shape[0] or col >= navigable.shape[1]:
        return False
    return navigable[row, col]


@numba.njit(cache=True)
def free_part(grid, sx, sy, mx, my) -> float:
    """The largest fraction t in [0, 1] such that every sample of start + s * motion, s <= t, is navigable
    (samples half a cell apart) in ``grid`` (a :class:`MotionGrid`)."""
    length = math.hypot(mx, my)
    if length < 1e-9:
        return 1.0
    count = max(2, int(math.ceil(length / (0.5 * grid.resolution))) + 1)
    previous = 0.0
    for i in range(count):
        t = i / (count - 1)
        if not _navigable_at(grid, sx + t * mx, sy + t * my):
            return previous
        previous = t
    return 1.0


@numba.njit(cache=True)
def _clearance_at(grid, x, y) -> float:
    """Clearance bilinear between cell centres, 0 beyond the grid."""
    clearance = grid.clearance
    fr = (y - grid.origin_y) / grid.resolution - 0.5
    fc = (x - grid.origin_x) / grid.resolution - 0.5
    r0 = int(math.floor(fr))
    c0 = int(math.floor(fc))
    ar = fr - r0
    ac = fc - c0
    total = 0.0
    for dr in range(2):
        for dc in range(2):
            r = r0 + dr
            c = c0 + dc
            if 0 <= r < clearance.shape[0] and 0 <= c < clearance.shape[1]:
                w = (ar if dr else 1.0 - ar) * (ac if dc else 1.0 - ac)
                total += w * clearance[r, c]
    return total


@numba.njit(cache=True)
def move_kernel(grid, sx, sy, motions, slide, ends, collided) -> None:
    """:func:`move_many` in ``grid`` (a :class:`MotionGrid`) from (sx, sy): end points into ``ends`` (N, 2),
    whether each move was cut short or deflected into ``collided`` (N,)."""
    res = grid.resolution
    for k in range(motions.shape[0]):
        mx = motions[k, 0]
        my = motions[k, 1]
        reached = free_part(grid, sx, sy, mx, my)
        if reached >= 1.0:
            ends[k, 0] = sx + mx
            ends[k, 1] = sy + my
            collided[k] = False
            continue
        px = sx + reached * mx
        py = sy + reached * my
        collided[k] = True
        ends[k, 0] = px
        ends[k, 1] = py
        if not slide:
            continue
        # The wall's normal: the clearance gradient near where the move was blocked.
        ahead = min(1.0, reached + 0.1)
        bx = sx + ahead * mx
        by = sy + ahead * my
        nx = 0.0
        ny = 0.0
        found = False
        for which in range(2):
            qx = px if which == 0 else bx
            qy = py if which == 0 else by
            gx = _clearance_at(grid, qx + res, qy) - _clearance_at(grid, qx - res, qy)
            gy = _clearance_at(grid, qx, qy + res) - _clearance_at(grid, qx, qy - res)
            norm = math.hypot(gx, gy)
            if norm > 1e-9:
                nx = gx / norm
                ny = gy / norm
                found = True
                break
        if not found:
            continue
        rx = (1.0 - reached) * mx
        ry = (1.0 - reached) * my
        dot = rx * nx + ry * ny
        if dot >= 0:
            continue
        ax = rx - dot * nx
        ay = ry - dot * ny
        if math.hypot(ax, ay) < 1e-6:
            continue
        part = free_part(grid, px, py, ax, ay)
        ends[k, 0] = px + part * ax
        ends[k, 1] = py + part * ay
