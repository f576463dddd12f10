"""What the rule agent keeps between steps: the sign faces it has seen, the directives they gave, and its
pose, free distances, walls and exploration state, all in its odometry frame."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from signnav.geometry import TURN_ANGLE

BINS = int(round(2 * math.pi / TURN_ANGLE))  # the headings the agent can face: multiples of its turn
WALL_SCANS, WALL_POINTS = 40, 32  # the last scans of walls kept (odometry frame), to find a room's middle


@dataclass
class Sighting:
    """A sign face as the agent last saw it, in its odometry frame."""

    position: np.ndarray
    facing: float
    mount: str
    arrow: str | None
    step: int
    weight: float = 0.0


@dataclass
class Directive:
    """What an arrow said: turn to ``heading`` at ``turn_point`` (odometry frame)."""

    sign: Sighting
    turn_point: np.ndarray
    heading: float
    passed: bool = False
    closest: float = math.inf  # the nearest the agent has come to the turn point (m), and at which step
    closest_step: int = 0

    def __post_init__(self) -> None:
        self.junction = self.turn_point.copy()  # the decision point, where the turn point may be moved from


@dataclass
class Memory:
    """All the agent keeps between steps; poses and points in its odometry frame."""

    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))
    step: int = 0
    last_action: int | None = None
    last_ahead: float | None = None
    last_depth: np.ndarray | None = None
    blocked: dict[int, np.ndarray] = field(default_factory=dict)  # heading bins a step did not move along
    free: np.ndarray = field(default_factory=lambda: np.full(BINS, np.nan))  # free distance per heading bin
    free_offset: np.ndarray = field(default_factory=lambda: np.full(BINS, 99))  # |bin offset| it was seen at
    free_at: np.ndarray = field(default_factory=lambda: np.zeros((BINS, 2)))  # where it was seen from
    trail: list[np.ndarray] = field(default_factory=list)  # positions, one per step
    walls: np.ndarray = field(default_factory=lambda: np.full((WALL_SCANS, WALL_POINTS, 2), np.nan))
    obstacles: np.ndarray = field(  # the same scans at body height (furniture too), to find a way round
        default_factory=lambda: np.full((WALL_SCANS, WALL_POINTS, 2), np.nan)
    )
    scan_turns: int = 0
    room_turns: int = 0  # turns left of the look round a room before stopping; -1: done
    goal: np.ndarray | None = None  # where the agent will STOP, once an arrival mark is seen
    goal_closest: float = math.inf  # the nearest the agent has come to the goal (m), and at which step
    goal_closest_step: int = 0
    detour: np.ndarray | None = None  # a point to make for round what stands between the agent and the goal
    arrival: Sighting | None = None
    directive: Directive | None = None
    passed: list[Directive] = field(default_factory=list)
    unread: Sighting | None = None
    explore_heading: float | None = None
    explore_from: np.ndarray = field(default_factory=lambda: np.zeros(2))
    explore_target: np.ndarray | None = None
    panorama: np.ndarray = field(
        default_factory=lambda: np.full((360, 2), np.nan)
    )  # a look round's obstacles
    visited: list[np.ndarray] = field(default_factory=list)  # where the agent has been, every few steps
