"""The oracle: the expert action from any pose, for teacher forcing and DAgger.

From a pose the oracle weighs the forward move the agent would make after each of its reachable turns: for
15-degree turns, the 24 headings ``heading + k * 15 deg``, k = -11..12, each moved 0.25 m with the agent's
own motion (:func:`signnav.sim.agent.move`, sliding along walls). It then picks one heading:

- **On the reference path** (within ``on_path_m`` of it, with a clear straight line to the look-ahead point
  ``lookahead_m`` further along the path than the nearest point): the heading closest to the direction of
  the look-ahead point, among the moves that lower the geodesic distance to the goal and hit no wall.
- **Off it**, or where no such move exists: the heading whose move lowers the geodesic distance most (a
  move that touches a wall counts ``collision_penalty`` metres less).

Among the headings within a slack of the best (``heading_slack`` on the path, ``progress_slack`` off it) it
takes the one that needs the fewest turns, so the current heading is kept while it is nearly as good, and the
agent does not dither. It then turns towards that heading (TURN_LEFT or TURN_RIGHT, whichever is shorter, left
for a half turn) or, when it is the current one, moves forward. Within ``stop_distance`` (geodesic) of the
goal, or where no move gets closer, it stops.

Why it never loops: the choice is a pure function of the pose, and at a fixed position the set of headings
within the slack does not depend on the current heading (for a turn angle that divides a full turn, as 15
degrees does); so turning brings the agent monotonically to the chosen heading (at most 12 turns), and every
forward move it makes strictly lowers the geodesic distance. Without actuation noise each rollout therefore
ends in a STOP, whatever the start pose.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from signnav.geometry import Action, Pose2
from signnav.metrics import distance_to_polyline
from signnav.navigation.grid import NavGrid
from signnav.navigation.paths import geodesic_field
from signnav.navigation.tiled_field import TiledField, tiled_value
from signnav.sim.agent import MotionConfig, free_part, motion_grid, move_kernel, step


@dataclass(frozen=True)
class OracleConfig:
    """How the oracle picks actions.

    Attributes:
        stop_distance: geodesic distance to the goal (m) within which the oracle stops; keep it well inside
            the success radius (1 m in the paper).
        lookahead_m: how far along the reference path, beyond the point nearest the agent, it steers to (m).
            A longer look-ahead cuts the path's curves: on the tests' building, mean NDTW 0.94 at 0.5 m,
            0.92 at 1 m, 0.89 at 1.5 m.
        on_path_m: distance to the reference path (m) within which the agent counts as on it.
        heading_slack: radians by which the current heading may be further from the look-ahead direction than
            the best heading before the oracle turns (on the path).
        progress_slack: metres of progress per move by which the current heading may fall short of the best
            before the oracle turns (off the path).
        collision_penalty: metres of progress a move that touches a wall is counted short (off the path), so
            that the expert keeps clear of walls where it can.
        alternative_slack: the heading slack (radians) of the expert's second opinion,
            :meth:`Oracle.alternative`: the same rules with this slack (or ``heading_slack``, if larger).
            With 15-degree turns the default expert's turn is often one of two equally good actions (turning
            now or a step later), and the second opinion is the other one: on lsi train episodes branched at
            every step, the pair of the two lies within the actions as good as the expert's (the same
            success, no more steps, NDTW within 0.02) at 96 % of the steps and covers them at 95 % with 15
            degrees (40 episodes, ``benchmarks/label_ambiguity.py``). Training may count either as right.
    """

    stop_distance: float = 0.25
    lookahead_m: float = 0.25
    on_path_m: float = 0.5
    heading_slack: float = 0.0
    progress_slack: float = 0.02
    collision_penalty: float = 0.1
    alternative_slack: float = math.radians(15.0)

    def __post_init__(self) -> None:
        if not 0.0 < self.stop_distance <= 5.0:
            raise ValueError(f"OracleConfig.stop_distance must be in (0, 5] m, got {self.stop_distance}")
        if not 0.0 < self.lookahead_m <= 10.0:
            raise ValueError(f"OracleConfig.lookahead_m must be in (0, 10] m, got {self.lookahead_m}")
        if self.on_path_m < 0:
            raise ValueError(
                f"OracleConfig.on_path_m must be >= 0 m (0: never follow the path), got {self.on_path_m}"
            )
        if not 0.0 <= self.heading_slack < math.pi:
            raise ValueError(
                f"OracleConfig.heading_slack must be in [0, pi) radians, got {self.heading_slack}"
            )
        if self.progress_slack < 0:
            raise ValueError(f"OracleConfig.progress_slack must be >= 0 m, got {self.progress_slack}")
        if self.collision_penalty < 0:
            raise ValueError(f"OracleConfig.collision_penalty must be >= 0 m, got {self.collision_penalty}")
        if not 0.0 <= self.alternative_slack < math.pi:
            raise ValueError(
                f"OracleConfig.alternative_slack must be in [0, pi) radians, got {self.alternative_slack}"
            )


class OracleRules(NamedTuple):
    """An :class:`OracleConfig` and the agent's motion, as the compiled decision takes them.

    Attributes:
        turns: signed turn counts of the headings weighed (:func:`_turn_counts`).
        turn_angle, forward_step, slide: the agent's motion (:class:`~signnav.sim.agent.MotionConfig`).
        stop_distance, on_path_m, lookahead_m, heading_slack, progress_slack, collision_penalty: the config's.
    """

    turns: np.ndarray
    turn_angle: float
    forward_step: float
    slide: bool
    stop_distance: float
    on_path_m: float
    lookahead_m: float
    heading_slack: float
    progress_slack: float
    collision_penalty: float


class OracleWeighing(NamedTuple):
    """How the oracle weighs its headings at one pose (:meth:`Oracle.weigh`).

    Attributes:
        turns: (n,) signed turn counts of the headings (left positive; a half turn counted as left).
        score: (n,) each heading's score (higher is better; ``-inf`` where the oracle stops or for a move it
            does not take).
        slack: the oracle takes the heading needing the fewest turns among those within this of the best.
    """

    turns: np.ndarray
    score: np.ndarray
    slack: float


class ExpertRollout(NamedTuple):
    """The expert driving from a pose to its STOP (:meth:`Oracle.rollout`).

    Attributes:
        stopped: it called STOP within the action budget.
        pose: the pose it ended at.
        positions: (N, 2) the start position, then the position after each forward move that moved the
            agent (the path as the episode's metrics take it).
        actions: every action taken, the STOP included.
    """

    stopped: bool
    pose: Pose2
    positions: np.ndarray
    actions: list[Action]


class ReferencePolyline(NamedTuple):
    """A reference path in the floor plane, as the compiled decision takes it.

    Attributes:
        starts: (N, 2) the start of each of its N segments (of nonzero length).
        arc: (N + 1,) arc length at each segment's start, and at the end.
        end: (2,) its last point.
    """

    starts: np.ndarray
    arc: np.ndarray
    end: np.ndarray


class Oracle:
    """The expert for one goal (and, optionally, the reference path to it) in one navigable grid.

    Args:
        grid: the scene's navigable grid.
        goal: goal point, (x, y) or (x, y, z) in metres, world frame; it must be navigable.
        reference_path: (N, 2) or (N, 3) reference path ending at the goal, or None to follow the geodesic
            field alone.
        config: how actions are picked.
        motion: the agent's motion (step length, turn angle, sliding), as the simulator applies it.
        field: the goal's geodesic field (:func:`signnav.navigation.paths.geodesic_field`), if already known
            (see :class:`GoalFieldCache`); computed otherwise.
    """

    def __init__(
        self,
        grid: NavGrid,
        goal: np.ndarray,
        reference_path: np.ndarray | None = None,
        config: OracleConfig | None = None,
        motion: MotionConfig | None = None,
        field: TiledField | np.ndarray | None = None,
    ) -> None:
        goal = np.asarray(goal, dtype=np.float64)
        if goal.shape not in ((2,), (3,)):
            raise ValueError(f"Oracle goal must have shape (2,) or (3,), got {goal.shape}")
        self.grid = grid
        self.goal = goal[:2].copy()
        self.config = config or OracleConfig()
        self.motion = motion or MotionConfig()
        if field is None:
            field = geodesic_field(grid, self.goal)
        if tuple(field.shape) != grid.shape:
            raise ValueError(f"Oracle field has shape {tuple(field.shape)}, the grid {grid.shape}")
        self.field = field if isinstance(field, TiledField) else TiledField.from_dense(grid, field)
        self._rules = OracleRules(
            _turn_counts(self.motion.turn_angle),
            float(self.motion.turn_angle),
            float(self.motion.forward_step),
            bool(self.motion.slide),
            self.config.stop_distance,
            self.config.on_path_m,
            self.config.lookahead_m,
            self.config.heading_slack,
            self.config.progress_slack,
            self.config.collision_penalty,
        )
        self._alternative_slack = max(self.config.heading_slack, self.config.alternative_slack)
        self._path = None if reference_path is None else _polyline(reference_path)
        # Its vertices, for distance_to_path (which a DAgger collection may ask at every step).
        self._vertices = None if self._path is None else np.vstack([self._path.starts, self._path.end])

    def distance_to_goal(self, xy: np.ndarray) -> float:
        """Geodesic distance (m) from a point (x, y) or (x, y, z) to the goal; inf where it is unreachable."""
        xy = np.asarray(xy, dtype=np.float64)
        ox, oy, res = self.grid.frame()
        return float(tiled_value(self.field.index, self.field.tiles, ox, oy, res, float(xy[0]), float(xy[1])))

    def distance_to_path(self, xy: np.ndarray) -> float:
        """Euclidean distance (m) from a point (x, y) or (x, y, z) to the nearest point of the reference path
        (inf without one)."""
        if self._vertices is None:
            return math.inf
        xy = np.asarray(xy, dtype=np.float64)[None, :2]
        return float(distance_to_polyline(xy, self._vertices)[0])

    def action(self, pose: Pose2) -> Action:
        """The expert action at ``pose`` (STOP where the goal cannot be reached from there)."""
        return self._decide(pose)[0]

    def alternative(self, pose: Pose2) -> Action:
        """The expert's second opinion at ``pose``: its action with ``config.alternative_slack`` of heading
        slack (see :class:`OracleConfig`); :meth:`action`'s where the two agree, as off the path."""
        return self._decide(pose, both=True)[1]

    def actions(self, pose: Pose2) -> tuple[Action, Action]:
        """:meth:`action` and :meth:`alternative` at ``pose``, from one weighing of the moves."""
        return self._decide(pose, both=True)

    def rollout(self, pose: Pose2, max_actions: int = 500, first: int | None = None) -> ExpertRollout:
        """Drive the expert from ``pose`` (first taking ``first``, if given) until it stops or has taken
        ``max_actions`` actions, with the agent's motion and no noise: what happens if the agent hands over
        to the expert there (for scoring a state's actions, or a path's best ending)."""
        if max_actions < 1:
            raise ValueError(f"Oracle.rollout needs max_actions >= 1, got {max_actions}")
        positions, actions = [pose.position], []
        action = Action(first) if first is not None else self.action(pose)
        while True:
            actions.append(action)
            if action == Action.STOP:
                return ExpertRollout(True, pose, np.array(positions), actions)
            moved = step(self.grid, pose, action, self.motion).pose
            if action == Action.MOVE_FORWARD and np.any(moved.position != positions[-1]):
                positions.append(moved.position)
            pose = moved
            if len(actions) >= max_actions:
                return ExpertRollout(False, pose, np.array(positions), actions)
            action = self.action(pose)

    def weigh(self, pose: Pose2) -> OracleWeighing:
        """How the oracle weighs its headings at ``pose``: the score of each (all ``-inf`` where it stops)
        and the slack within which it takes the one needing the fewest turns (left on a tie), which is
        :meth:`action`'s choice. For looking into its labels (``benchmarks/oracle_ties.py``)."""
        score, slack, _ = _weigh(*self._decision_arguments(pose))
        return OracleWeighing(self._rules.turns, score, slack)

    def _decide(self, pose: Pose2, both: bool = False) -> tuple[Action, Action]:
        slack = self._alternative_slack if both else -1.0  # -1: no second choice to weigh
        first, second = _decide(*self._decision_arguments(pose), slack)
        return Action(first), Action(second)

    def _decision_arguments(self, pose: Pose2) -> tuple:
        path = self._path
        return (
            motion_grid(self.grid),
            self.field.index,
            self.field.tiles,
            self._rules,
            _NO_PATH if path is None else path,
            path is not None,
            float(pose.x),
            float(pose.y),
            float(pose.heading),
        )


_NO_PATH = ReferencePolyline(np.zeros((1, 2)), np.ones(2), np.zeros(2))


@numba.njit(cache=True, inline="always")
def _field_at(field_index, field_tiles, grid, x, y) -> float:
    return tiled_value(field_index, field_tiles, grid.origin_x, grid.origin_y, grid.resolution, x, y)


@numba.njit(cache=True)
def _fewest_turns(turns, score, slack) -> int:
    """Among the headings scoring within ``slack`` of the best, the turn count of the nearest one (left on a
    tie); -999 if every score is -inf."""
    best = -np.inf
    for k in range(score.shape[0]):
        if score[k] > best:
            best = score[k]
    if not math.isfinite(best):
        return -999
    chosen = -999
    for k in range(score.shape[0]):
        if score[k] >= best - slack:
            t = turns[k]
            if chosen == -999 or abs(t) < abs(chosen) or (abs(t) == abs(chosen) and t > chosen):
                chosen = t
    return chosen


@numba.njit(cache=True)
def _decide(grid, field_index, field_tiles, rules, path, has_path, px, py, heading, second_slack):
    """The oracle's action code (see the module's rules), compiled: 0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT; and
    the code the same rules give with a heading slack of ``second_slack`` (the second opinion), from the
    same weighing of the moves: the first code again where ``second_slack`` is not above the rules' own, or
    off the path.

    ``grid`` is a :class:`~signnav.sim.agent.MotionGrid`, ``field_index``/``field_tiles`` the goal's
    geodesic field on it (a :class:`~signnav.navigation.tiled_field.TiledField`'s arrays),
    ``rules`` an :class:`OracleRules`, ``path`` a :class:`ReferencePolyline` (followed if ``has_path``).
    """
    score, slack, on_path = _weigh(grid, field_index, field_tiles, rules, path, has_path, px, py, heading)
    first = _fewest_turns(rules.turns, score, slack)
    second = first
    if on_path and second_slack > rules.heading_slack:
        second = _fewest_turns(rules.turns, score, second_slack)
    return _code(first), _code(second)


@numba.njit(cache=True)
def _weigh(grid, field_index, field_tiles, rules, path, has_path, px, py, heading):
    """The score of each heading of ``rules.turns`` and the slack the choice among them is made within, and
    whether the path's rule made them (``_decide``'s arguments): all ``-inf`` within the stop distance or
    where the goal cannot be reached; on the path, the path's rule unless no move on it makes progress; off
    it, the geodesic rule."""
    turns = rules.turns
    n = turns.shape[0]
    distance = _field_at(field_index, field_tiles, grid, px, py)
    if distance <= rules.stop_distance or not math.isfinite(distance):
        return np.full(n, -np.inf), 0.0, False
    headings = np.empty(n)
    motions = np.empty((n, 2))
    for k in range(n):
        headings[k] = heading + turns[k] * rules.turn_angle
        motions[k, 0] = math.cos(headings[k]) * rules.forward_step
        motions[k, 1] = math.sin(headings[k]) * rules.forward_step
    ends = np.empty((n, 2))
    collided = np.empty(n, dtype=np.bool_)
    move_kernel(grid, px, py, motions, rules.slide, ends, collided)
    progress = np.empty(n)
    for k in range(n):
        progress[k] = distance - _field_at(field_index, field_tiles, grid, ends[k, 0], ends[k, 1])
    direction = _path_direction(grid, rules, path, px, py) if has_path else np.nan
    if not math.isnan(direction):
        score = _path_scores(direction, headings, progress, collided)
        if np.isfinite(score).any():  # else no move on the path makes progress: the off-path rule
            return score, rules.heading_slack, True
    return _off_path_scores(rules, progress, collided), rules.progress_slack, False


@numba.njit(cache=True, inline="always")
def _code(chosen) -> int:
    """A chosen heading's turn count -> the action code (STOP where no move gets closer: -999)."""
    if chosen == -999:  # this is as near as the agent can come
        return 0
    if chosen == 0:
        return 1
    return 2 if chosen > 0 else 3


@numba.njit(cache=True)
def _off_path_scores(rules, progress, collided) -> np.ndarray:
    """Off the path: each heading's score is the progress its move makes towards the goal (less the
    collision penalty); ``-inf`` for a move that gets no closer."""
    n = progress.shape[0]
    score = np.empty(n)
    for k in range(n):
        score[k] = progress[k] - rules.collision_penalty * collided[k] if progress[k] > 0 else -np.inf
    return score


@numba.njit(cache=True)
def _path_direction(grid, rules, path, px, py) -> float:
    """On the reference path, the direction (radians) to its look-ahead point; NaN off the path or where
    the look-ahead point is not in clear view."""
    # The nearest vertex of the reference path, and the first vertex lookahead_m further along: stepping
    # from vertex to vertex keeps the agent's positions in step with the path's (what NDTW compares).
    starts = path.starts
    end = path.end
    best_gap = np.inf
    nearest = 0
    count = starts.shape[0] + 1
    for i in range(count):
        vx = starts[i, 0] if i < count - 1 else end[0]
        vy = starts[i, 1] if i < count - 1 else end[1]
        gap = math.hypot(vx - px, vy - py)
        if gap < best_gap:
            best_gap = gap
            nearest = i
    if not best_gap <= rules.on_path_m:
        return np.nan
    j = nearest + 1
    while j < count - 1 and path.arc[j] - path.arc[nearest] < rules.lookahead_m - 1e-6:
        j += 1
    j = min(j, count - 1)
    dx = (starts[j, 0] if j < count - 1 else end[0]) - px
    dy = (starts[j, 1] if j < count - 1 else end[1]) - py
    if not (
        math.hypot(dx, dy) >= 1e-6 and (rules.lookahead_m <= 0.5 or free_part(grid, px, py, dx, dy) >= 1.0)
    ):
        return np.nan
    return math.atan2(dy, dx)


@numba.njit(cache=True)
def _path_scores(direction, headings, progress, collided) -> np.ndarray:
    """On the path: each heading's score is minus its angle from ``direction``, among the moves that make
    progress and do not collide (``-inf`` for the others)."""
    n = headings.shape[0]
    score = np.empty(n)
    for k in range(n):
        if progress[k] > 0 and not collided[k]:
            g = (headings[k] - direction + math.pi) % (2.0 * math.pi) - math.pi
            score[k] = -abs(g)
        else:
            score[k] = -np.inf
    return score


class GoalFieldCache:
    """Geodesic fields of recent goals, least recently used first out, so that episodes to the same goal
    share one field, computed once.

    A field takes a while to compute (measured on one core: about 40 ms for the 532 x 700 cells of the tests'
    34 m x 25 m building; 140 to 160 ms for the 0.8 to 1.4 million cells of a procedural building of about
    1,400 m2; 1.4 to 2.5 s, ``goal_field_s`` of ``signnav bench sim``, for the 13 million cells of a 10,000 m2
    hospital of the long-horizon preset). It is kept as a
    :class:`~signnav.navigation.tiled_field.TiledField`, the tiles of the grid where the agent can be, in
    float32: about 15 MB for such a hospital (its full array is 54 MB), a few MB for an lsi building. The
    default bound holds every place of two long-horizon hospitals (26 each) or of many lsi buildings, so that
    after the first episode to each goal no episode waits for a field. Cached fields are read-only.

    Args:
        max_fields: how many fields to keep.
        max_bytes: how much memory they may take together (the most recent one is always kept).
    """

    def __init__(self, max_fields: int = 256, max_bytes: int = 2**30) -> None:
        if max_fields < 1:
            raise ValueError(f"GoalFieldCache.max_fields must be >= 1, got {max_fields}")
        if max_bytes < 1:
            raise ValueError(f"GoalFieldCache.max_bytes must be >= 1, got {max_bytes}")
        self.max_fields = max_fields
        self.max_bytes = max_bytes
        self._fields: OrderedDict[tuple, TiledField] = OrderedDict()

    def field(self, scene_id: str, grid: NavGrid, goal: np.ndarray) -> TiledField:
        """The geodesic field of ``goal`` ((x, y) or (x, y, z), m) in scene ``scene_id``,
        whose grid is ``grid``."""
        goal = np.asarray(goal, dtype=np.float64)[:2]
        # The grid's shape and agent radius join the key, so that two grids of one scene cannot mix.
        key = (scene_id, round(float(goal[0]), 3), round(float(goal[1]), 3), grid.shape, grid.agent_radius)
        if key in self._fields:
            self._fields.move_to_end(key)
            return self._fields[key]
        field = TiledField.from_dense(grid, geodesic_field(grid, goal))
        self._fields[key] = field
        while len(self._fields) > 1 and (
            len(self._fields) > self.max_fields
            or sum(f.nbytes for f in self._fields.values()) > self.max_bytes
        ):
            self._fields.popitem(last=False)
        return field

    @property
    def nbytes(self) -> int:
        """Memory the cached fields take."""
        return sum(f.nbytes for f in self._fields.values())

    def __len__(self) -> int:
        return len(self._fields)

    def clear(self) -> None:
        self._fields.clear()


def _polyline(points: np.ndarray) -> ReferencePolyline:
    """A reference path (N, 2) or (N, 3) as a polyline in the floor plane, its zero-length
    segments left out."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3) or len(points) < 2:
        raise ValueError(f"reference_path must have shape (N, 2) or (N, 3) with N >= 2, got {points.shape}")
    points = points[:, :2]
    seg = np.diff(points, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 1e-9
    if not keep.any():
        raise ValueError("reference_path has no length")
    arc = np.concatenate([[0.0], np.cumsum(length[keep])])  # arc length at each segment's start
    return ReferencePolyline(points[:-1][keep], arc, points[-1])


def _turn_counts(turn_angle: float) -> np.ndarray:
    """Signed turn counts k (left positive) of the distinct headings reachable by turning: k = -11..12 for
    15-degree turns (a half turn is counted as left)."""
    most = int(math.floor(math.pi / turn_angle + 1e-9))
    lowest = -most + 1 if abs(most * turn_angle - math.pi) < 1e-9 else -most
    return np.arange(lowest, most + 1)
