"""The agent's body: a cylinder that moves by the discrete actions of VLN-CE and slides along walls.

A forward move that would bring the agent's centre off the navigable cells (closer to a wall or obstacle than
its radius) is cut to its navigable part and the rest slides along the wall: the blocked motion loses its
component along the wall's normal (from the clearance field's gradient). The centre never leaves the
navigable cells, which are checked every half cell along a move, so the agent never passes through a wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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


@dataclass(frozen=True)
class StepResult:
    """Where an action left the agent, and whether a wall stopped or deflected it."""

    pose: Pose2
    collided: bool


def step(
    grid: NavGrid, pose: Pose2, action: int, config: MotionConfig | None = None, rng: np.random.Generator | None = None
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
    reached = _free_part(grid, start, motion)
    if reached >= 1.0:
        return start + motion, False
    stop = start + reached * motion
    if not slide:
        return stop, True
    normal = _wall_normal(grid, start + min(1.0, reached + 0.1) * motion, stop)
    rest = (1.0 - reached) * motion
    along = rest - (rest @ normal) * normal if normal is not None and rest @ normal < 0 else np.zeros(2)
    if np.linalg.norm(along) < 1e-6:
        return stop, True
    return stop + _free_part(grid, stop, along) * along, True


def _free_part(grid: NavGrid, start: np.ndarray, motion: np.ndarray) -> float:
    """The largest fraction t in [0, 1] such that every sample of start + s * motion, s <= t, is navigable."""
    length = float(np.linalg.norm(motion))
    if length < 1e-9:
        return 1.0
    count = max(2, int(math.ceil(length / (0.5 * grid.resolution))) + 1)
    t = np.linspace(0.0, 1.0, count)
    ok = grid.is_navigable(start + t[:, None] * motion)
    if ok.all():
        return 1.0
    first_blocked = int(np.argmin(ok))
    return float(t[first_blocked - 1]) if first_blocked > 0 else 0.0


def _wall_normal(grid: NavGrid, blocked: np.ndarray, near: np.ndarray) -> np.ndarray | None:
    """Unit normal of the wall that blocked a move: the clearance gradient near the blocking point."""
    h = grid.resolution
    for point in (near, blocked):
        gx = float(grid.clearance_at(point + [h, 0.0]) - grid.clearance_at(point - [h, 0.0]))
        gy = float(grid.clearance_at(point + [0.0, h]) - grid.clearance_at(point - [0.0, h]))
        norm = math.hypot(gx, gy)
        if norm > 1e-9:
            return np.array([gx, gy]) / norm
    return None
