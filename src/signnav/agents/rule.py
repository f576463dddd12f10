"""The rule-based baseline: read the arrow, walk to the sign's decision point, turn the way it points.

After the rule-based agent of "No Map No Problem" (Liang et al. 2020), as the SignNav paper uses it: no map,
hand-made rules that tie what a sign says to points remembered in the agent's own odometry frame. Per step it

1. integrates its own actions into a pose (x, y, heading) from where the episode started: turns of 15
   degrees, forward steps of 0.25 m, counted shorter when the depth showed less room ahead and as nothing
   when the depth image did not change (something beside the agent, out of view, held it);
2. turns the depth image into a scan (the nearest obstacle of each column between the floor and head
   height) and keeps, per heading it can face, how far it could walk that way from where it is;
3. when a hint is shown, reads its arrow by matching the binarised crop against templates drawn with
   :func:`signnav.scenes.textures.arrow_glyph` (shifted, scaled and sheared a little), and puts the sign face
   in the odometry frame from the depth inside the hint box: where it is, which way it faces (a line fitted
   to the box's columns), and whether it hangs (above head height, nothing just beside it) or is on a wall.

The rules, the first that applies:

- an *arrival* mark has been read: make for the goal in front of it and STOP within ``stop_radius`` of it.
  A hanging mark hangs 1.5 m beyond its goal; a wall one faces its room, whose goal is in the middle, so the
  agent looks round once near it and takes the middle of the stretch of the mark's normal line that is
  farthest from the walls seen (the start of that stretch where it runs on, as in a corridor's dead end);
- an arrow has been read: walk to the decision point of its face (in front of a wall face, beyond a hanging
  one), then turn to the face's approach heading plus the arrow's turn (0, 45, 90 or 180 degrees) and
  follow the corridor that way. "back" read on the face's own approach turns round at once. A nearer face
  read on the way replaces the directive, a farther one does not, nor one beside or behind a decision point
  just passed, nor any face of a decision point already passed;
- a sign is seen that cannot be read (its glyph cut by the image border) and no arrow is known: walk
  towards it;
- nothing useful is known: turn a full circle, looking for signs and recording the obstacles round about,
  then make for the open way (a corridor, a doorway) that leads farthest into places not yet visited, and
  follow it; look round again after ``explore_rescan_m`` or when stuck.

Steering picks, among the 24 headings, the one nearest the wanted heading with enough free room (unknown
headings are tried), and steps forward rather than turn back and forth. The agent reads only the
observation's ``depth``, ``hint``, ``hint_box`` and ``hint_visible``, and of the episode only the
destination's name (the hint is already for it).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np

from signnav.agents.base import register_agent
from signnav.episodes.format import Episode
from signnav.geometry import FORWARD_STEP_M, TURN_ANGLE, Action
from signnav.scenes.semantics import ARROW_CLASSES
from signnav.scenes.textures import arrow_glyph

# The turn (degrees, counter-clockwise) that each arrow class stands for, relative to the approach heading.
ARROW_TURN_DEG = {"straight": 0.0, "straight_left": 45.0, "left": 90.0, "straight_right": -45.0, "right": -90.0,
                  "back": 180.0}
TEMPLATE_CELLS = 16  # crops and templates are compared at 16 x 16 cells
TEMPLATE_SHIFTS = (-2, -1, 0, 1, 2)  # cells a template may be shifted by in x and y
TEMPLATE_SCALES = (0.9, 1.0, 1.1)
TEMPLATE_SHEARS = (-0.35, 0.0, 0.35)  # vertical shear of a glyph seen from the side
# Glyph centres lower than this (m) are on walls, higher than the next one hang (between: see the depth).
WALL_GLYPH_MAX_Z, HANGING_GLYPH_MIN_Z = 1.98, 2.32


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _rotation(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _rotate(vector: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


# -- reading the arrow ----------------------------------------------------------------------------------------


def glyph_mask(crop: np.ndarray) -> np.ndarray:
    """(h, w) float mask of the white glyph in a hint crop: bright and grey pixels within the rows and columns
    that the green board spans (a wall or floor beside the board is grey too)."""
    crop = np.asarray(crop, dtype=np.float32)
    red, green = crop[..., 0], crop[..., 1]
    board = green > red + 25.0  # the board's red is 0 in any light; the glyph's is as bright as its green
    rows, cols = board.mean(axis=1) > 0.1, board.mean(axis=0) > 0.1
    if not rows.any() or not cols.any():
        return np.zeros(red.shape, dtype=np.float32)
    r0, r1 = np.flatnonzero(rows)[[0, -1]]
    c0, c1 = np.flatnonzero(cols)[[0, -1]]
    inside = np.zeros(red.shape, dtype=bool)
    inside[r0 : r1 + 1, c0 : c1 + 1] = True
    top = float(red[inside].max())
    if top < 30.0:
        return np.zeros(red.shape, dtype=np.float32)
    return ((red > 0.5 * top) & inside & ~board).astype(np.float32)


def _cells(mask: np.ndarray) -> np.ndarray:
    """A mask averaged down to TEMPLATE_CELLS x TEMPLATE_CELLS."""
    size = mask.shape[0] - mask.shape[0] % TEMPLATE_CELLS
    k = size // TEMPLATE_CELLS
    return mask[:size, :size].reshape(TEMPLATE_CELLS, k, TEMPLATE_CELLS, k).mean(axis=(1, 3))


@lru_cache(maxsize=8)
def _templates(crop_margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(labels (K,), unit-norm zero-mean templates (K, cells * cells)) of every arrow class, shift and scale,
    drawn where a hint crop with ``crop_margin`` shows its glyph."""
    supersample, hi = 4, 256
    n = TEMPLATE_CELLS * supersample
    labels, rows = [], []
    for arrow in ARROW_CLASSES:
        glyph = arrow_glyph(arrow, hi)[..., 0] > 127
        for scale, shear, dy, dx in itertools.product(TEMPLATE_SCALES, TEMPLATE_SHEARS, TEMPLATE_SHIFTS, TEMPLATE_SHIFTS):
            centres = (np.arange(n) + 0.5) / n - 0.5  # crop coordinates, from the crop's centre
            cx, cy = np.meshgrid(centres - dx / TEMPLATE_CELLS, centres - dy / TEMPLATE_CELLS)
            cy = cy - shear * cx  # a face seen obliquely: its vertical edges shortened towards the far side
            gx = cx * (1 + 2 * crop_margin) / scale + 0.5
            gy = cy * (1 + 2 * crop_margin) / scale + 0.5
            ix, iy = np.floor(gx * hi).astype(int), np.floor(gy * hi).astype(int)
            inside = (ix >= 0) & (ix < hi) & (iy >= 0) & (iy < hi)
            image = np.zeros((n, n), dtype=np.float32)
            image[inside] = glyph[iy[inside], ix[inside]]
            cells = _cells(image).ravel()
            cells = cells - cells.mean()
            rows.append(cells / max(float(np.linalg.norm(cells)), 1e-6))
            labels.append(arrow)
    return np.array(labels), np.array(rows, dtype=np.float32)


def read_arrow(crop: np.ndarray, crop_margin: float = 0.1) -> tuple[str | None, float]:
    """(arrow class, match score in [-1, 1]) of a hint crop, by its best-matching glyph template; (None, 0)
    for a blank crop. ``crop_margin``: the fraction of the glyph's size that the crop shows beyond each side."""
    mask = glyph_mask(crop)
    if mask.sum() < 0.02 * mask.size:
        return None, 0.0
    size = mask.shape[0] - mask.shape[0] % TEMPLATE_CELLS
    if size < TEMPLATE_CELLS:
        return None, 0.0
    cells = _cells(mask[:size, :size]).ravel()
    cells = cells - cells.mean()
    norm = float(np.linalg.norm(cells))
    if norm < 1e-6:
        return None, 0.0
    labels, templates = _templates(float(crop_margin))
    scores = templates @ (cells / norm)
    best = int(np.argmax(scores))
    return str(labels[best]), float(scores[best])


# -- the agent's knobs ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RuleAgentConfig:
    """The rule agent's knobs: what it assumes of its body and camera, and its thresholds.

    Attributes:
        hfov_deg: the camera's horizontal field of view, degrees.
        camera_height_m: the camera's height above the floor.
        max_depth: the depth image's clipping distance.
        agent_radius: the agent's radius (m), which a forward step stops short by at a wall.
        body_radius: half the width (m) the agent keeps free ahead of it (its radius and a margin).
        crop_margin: the fraction of the glyph's size the hint crop shows beyond each side of it.
        min_read_score: a template match below this is not trusted.
        min_clipped_read_score: nor one below this of an arrival mark the image border cuts (no arrow is
            read from a cut glyph).
        hanging_goal_m: a hanging arrival mark hangs this far beyond its goal.
        wall_goal_range_m: (least, most) distance of a goal from its wall-mounted arrival mark, as the agent
            assumes it (the signage puts them 1.2 to 3.9 m apart; at most 3.3 m is within 1 m of nearly all).
        wall_turn_m: a wall face's decision point is this far in front of it.
        hanging_turn_m: a hanging face's decision point is this far beyond it.
        stop_radius: STOP when the estimated goal is this near.
        explore_rescan_m: without a sign, look around again after walking this far.
    """

    hfov_deg: float = 90.0
    camera_height_m: float = 1.25
    max_depth: float = 10.0
    agent_radius: float = 0.2
    body_radius: float = 0.25
    crop_margin: float = 0.1
    min_read_score: float = 0.5
    min_clipped_read_score: float = 0.75
    hanging_goal_m: float = 1.5
    wall_goal_range_m: tuple[float, float] = (1.15, 3.3)
    wall_turn_m: float = 1.4
    hanging_turn_m: float = 1.1
    stop_radius: float = 0.45
    explore_rescan_m: float = 8.0

    def __post_init__(self) -> None:
        if not 10.0 <= self.hfov_deg <= 170.0:
            raise ValueError(f"RuleAgentConfig.hfov_deg must be in [10, 170], got {self.hfov_deg}")
        if self.body_radius <= 0 or self.stop_radius <= 0:
            raise ValueError("RuleAgentConfig.body_radius and stop_radius must be positive")
        if not 0 < self.wall_goal_range_m[0] <= self.wall_goal_range_m[1]:
            raise ValueError(f"RuleAgentConfig.wall_goal_range_m must be (least, most) > 0, got {self.wall_goal_range_m}")


# -- what the depth shows -------------------------------------------------------------------------------------


class DepthGeometry:
    """Pixel rays of a depth image of shape (H, W): scans and sign faces in the agent's frame (x ahead, y left)."""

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
            raise ValueError(f"a scan's heights must be below and above the camera's ({h} m), got {low} and {high}")
        key = (low, high, every)
        if key not in self._limits:  # a pixel is between the two heights when its depth is below its row's limit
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
        """"wall" or "hanging": by the glyph's height (hanging faces are above head height, wall faces about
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


# -- the agent -----------------------------------------------------------------------------------------------

BINS = int(round(2 * math.pi / TURN_ANGLE))  # the headings the agent can face: multiples of its turn
VIEW_BINS = (-2, -1, 0, 1, 2)  # the heading bins (relative) whose free distance one depth image measures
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

    def __post_init__(self) -> None:
        self.junction = self.turn_point.copy()  # the decision point, where the turn point may be moved from


@dataclass
class _Memory:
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
    scan_turns: int = 0
    room_turns: int = 0  # turns left of the look round a room before stopping; -1: done
    goal: np.ndarray | None = None  # where the agent will STOP, once an arrival mark is seen
    arrival: Sighting | None = None
    directive: Directive | None = None
    passed: list[Directive] = field(default_factory=list)
    unread: Sighting | None = None
    explore_heading: float | None = None
    explore_from: np.ndarray = field(default_factory=lambda: np.zeros(2))
    explore_target: np.ndarray | None = None
    panorama: np.ndarray = field(default_factory=lambda: np.full((360, 2), np.nan))  # a look round's obstacles
    visited: list[np.ndarray] = field(default_factory=list)  # where the agent has been, every few steps


@register_agent("rule")
class RuleAgent:
    """The rule-based baseline (Liang et al. 2020, as the SignNav paper runs it); see the module docstring."""

    privileged = False

    def __init__(self, config: RuleAgentConfig | None = None, **overrides: Any) -> None:
        base = config or RuleAgentConfig()
        self.config = replace(base, **overrides) if overrides else base
        self._geometry: DepthGeometry | None = None
        self.memory = _Memory()
        self.destination = ""

    def reset(self, episode: Episode) -> None:
        self.destination = episode.goal.place  # all it reads of the episode; the hint is already for it
        self.memory = _Memory(scan_turns=BINS)

    def act(self, observation: dict[str, Any]) -> int:
        depth = np.asarray(observation["depth"], dtype=np.float32)
        depth = depth[..., 0] if depth.ndim == 3 else depth
        if self._geometry is None or (self._geometry.height, self._geometry.width) != depth.shape:
            self._geometry = DepthGeometry(depth.shape[0], depth.shape[1], self.config)
        memory = self.memory
        scan = self._geometry.scan(depth)
        coarse = depth[::4, ::4]
        stuck = memory.last_depth is not None and bool(np.abs(coarse - memory.last_depth).max() < 1e-4)
        self._integrate(stuck)
        walls = self._geometry.scan(depth, low=1.0, every=max(1, depth.shape[1] // WALL_POINTS))[:WALL_POINTS]
        memory.walls[memory.step % WALL_SCANS, : len(walls)] = memory.pose[:2] + walls @ _rotation(memory.pose[2]).T
        # How far a forward step can go before the body meets what the depth shows: a step is counted that long.
        ahead = float(free_distances(scan, np.zeros(1), self.config.agent_radius, self.config.max_depth)[0])
        self._measure_free(scan)
        if memory.scan_turns > 0:
            self._record_panorama(scan)
        if memory.step % 4 == 0:
            memory.visited.append(memory.pose[:2].copy())
        if int(observation["hint_visible"]):
            self._see(observation, depth, scan)
        action = self._decide()
        memory.last_action, memory.last_ahead, memory.last_depth = action, ahead, coarse
        memory.trail.append(memory.pose[:2].copy())
        memory.step += 1
        return int(action)

    # -- odometry and memory ----------------------------------------------------------------------------------

    def _integrate(self, stuck: bool) -> None:
        """Dead reckoning of the last action; a forward step counts as long as the way ahead was free, and as
        nothing when the depth image has not changed (something beside the agent, out of view, held it)."""
        memory = self.memory
        x, y, heading = memory.pose
        if memory.last_action == Action.TURN_LEFT:
            heading = _wrap(heading + TURN_ANGLE)
        elif memory.last_action == Action.TURN_RIGHT:
            heading = _wrap(heading - TURN_ANGLE)
        elif memory.last_action == Action.MOVE_FORWARD:
            moved = min(FORWARD_STEP_M, memory.last_ahead if memory.last_ahead is not None else FORWARD_STEP_M)
            if stuck:
                moved = 0.0
                memory.blocked[self._bin(heading)] = np.array([x, y])
            x, y = x + moved * math.cos(heading), y + moved * math.sin(heading)
        memory.pose = np.array([x, y, heading])

    def _bin(self, heading: float) -> int:
        return int(round(heading / TURN_ANGLE)) % BINS

    def _measure_free(self, scan: np.ndarray) -> None:
        """Keep, per heading bin, the free distance the depth shows (measured nearest the image's centre)."""
        memory, config = self.memory, self.config
        here, k0 = memory.pose[:2], self._bin(memory.pose[2])
        offsets = np.array(VIEW_BINS, dtype=np.float64) * TURN_ANGLE
        free = free_distances(scan, offsets, config.body_radius, config.max_depth)
        moved = np.linalg.norm(memory.free_at - here, axis=1)
        for off, distance in zip(VIEW_BINS, free, strict=True):
            k = (k0 + off) % BINS
            if moved[k] > 0.05 or abs(off) <= memory.free_offset[k] or np.isnan(memory.free[k]):
                memory.free[k], memory.free_offset[k], memory.free_at[k] = distance, abs(off), here

    def _free_now(self) -> np.ndarray:
        """(BINS,) free distance per heading bin from here: NaN where unknown or seen from too far away."""
        memory = self.memory
        here = memory.pose[:2]
        moved = np.linalg.norm(memory.free_at - here, axis=1)
        free = np.where(moved > 0.6, np.nan, memory.free - moved)
        for k, where in list(memory.blocked.items()):
            if np.linalg.norm(where - here) < 0.3:
                free[k] = 0.0  # a step this way did not move the agent
            else:
                del memory.blocked[k]
        return free

    def _to_world(self, point: np.ndarray) -> np.ndarray:
        x, y, heading = self.memory.pose
        return np.array([x, y]) + _rotate(point, heading)

    def _see(self, observation: dict[str, Any], depth: np.ndarray, scan: np.ndarray) -> None:
        geometry, memory, config = self._geometry, self.memory, self.config
        assert geometry is not None
        feature = np.asarray(observation["hint_box"], dtype=np.float64)
        box = feature[:4] * [geometry.width, geometry.height, geometry.width, geometry.height]
        face = geometry.sign_face(depth, box)
        if face is None:
            return
        centre, facing, mount = face
        clipped = box[0] <= 0.5 or box[1] <= 0.5 or box[2] >= geometry.width - 0.5 or box[3] >= geometry.height - 0.5
        arrow, score = read_arrow(observation["hint"], config.crop_margin)
        # A glyph the border cuts is stretched over the whole crop: only the ring of an arrival mark survives that.
        if score < config.min_read_score or (clipped and (arrow != "arrival" or score < config.min_clipped_read_score)):
            arrow = None
        sighting = Sighting(self._to_world(centre), _wrap(facing + memory.pose[2]), mount, arrow, memory.step)
        if arrow is None:
            memory.unread = sighting
        elif arrow == "arrival":
            memory.arrival = _merged(memory.arrival, sighting, float(box[2] - box[0]))
        else:
            current = memory.directive.sign if memory.directive is not None else None
            if current is not None and current.arrow != sighting.arrow:
                current = None
            self._follow(_merged(current, sighting, float(box[2] - box[0])))

    def _follow(self, sign: Sighting) -> None:
        """Take an arrow's directive, unless it is of a decision point passed or farther than the one ahead."""
        memory, config = self.memory, self.config
        heading_in = _wrap(sign.facing + math.pi)
        facing = np.array([math.cos(sign.facing), math.sin(sign.facing)])
        here = memory.pose[:2]
        if sign.mount == "wall":
            point = sign.position + config.wall_turn_m * facing
        else:
            point = sign.position - config.hanging_turn_m * facing
        new = Directive(sign, point, _wrap(heading_in + math.radians(ARROW_TURN_DEG[sign.arrow or "straight"])))
        seen_from = here - sign.position
        if sign.arrow == "back" and seen_from @ facing > math.cos(math.radians(35)) * np.linalg.norm(seen_from):
            new.turn_point = here.copy()  # on the face's own approach: turn round here, not at the junction
        for old in memory.passed:
            if np.linalg.norm(old.sign.position - sign.position) < 2.0:
                return  # a face of a decision point already passed
        current = memory.directive
        if current is not None and current.passed and np.linalg.norm(here - current.junction) < 4.0:
            ahead = np.array([math.cos(current.heading), math.sin(current.heading)])
            if (point - current.junction) @ ahead < 1.0:
                return  # just turned: the next decision point is ahead, not beside or behind this one
        if current is not None and not current.passed:
            same = np.linalg.norm(current.sign.position - sign.position) < 1.0
            if not same and np.linalg.norm(point - here) > np.linalg.norm(current.junction - here) - 1.0:
                return  # the nearer decision point comes first (and two about as near must not take turns)
        memory.directive = new

    # -- deciding -------------------------------------------------------------------------------------------

    def _decide(self) -> int:
        memory = self.memory
        here = memory.pose[:2]
        if memory.arrival is not None:
            return self._arrive(memory.arrival)
        if memory.scan_turns > 0:
            memory.scan_turns -= 1
            if memory.scan_turns == 0:
                self._choose_way()
                memory.explore_from = here.copy()
                memory.trail.clear()
            return Action.TURN_LEFT
        directive = memory.directive
        if directive is not None and not directive.passed:
            offset = directive.turn_point - here
            distance = float(np.linalg.norm(offset))
            toward = math.atan2(offset[1], offset[0])
            blocked = self._free_now()[self._bin(toward)] < 0.3
            if distance < 0.6 or (distance < 1.6 and blocked):
                directive.passed = True
                memory.passed.append(directive)
                memory.explore_heading, memory.explore_from = directive.heading, here.copy()
                memory.explore_target = None
            else:
                return self._steer(toward, need=min(1.0, distance))
        if directive is None and memory.unread is not None and memory.step - memory.unread.step < 40:
            offset = memory.unread.position - here
            if np.linalg.norm(offset) > 1.5:
                return self._steer(math.atan2(offset[1], offset[0]), need=1.0)
        return self._explore()

    def _arrive(self, mark: Sighting) -> int:
        """Make for the goal in front of an arrival mark, looking round a wall mark's room first; STOP there."""
        memory, config = self.memory, self.config
        here, heading = memory.pose[:2], memory.pose[2]
        if memory.room_turns > 0:  # looking round the room, to see all its walls
            memory.room_turns -= 1
            if memory.room_turns == 0:  # seen: the goal is kept from now on, not moved as the agent turns
                memory.room_turns = -1
                memory.goal = arrival_goal(mark, memory.walls.reshape(-1, 2), None, config)
            return Action.TURN_LEFT
        looked = memory.room_turns < 0
        if memory.goal is None or not looked:
            memory.goal = arrival_goal(mark, memory.walls.reshape(-1, 2), here, config)
        offset = memory.goal - here
        distance = float(np.linalg.norm(offset))
        bearing = _wrap(math.atan2(offset[1], offset[0]) - heading)
        if mark.mount == "wall" and not looked and distance < 1.0:
            memory.room_turns = BINS
            return self._arrive(mark)
        if distance < config.stop_radius or (distance < 2 * config.stop_radius and abs(bearing) > math.radians(45)):
            return Action.STOP
        return self._steer(heading + bearing, need=min(1.0, distance))

    def _explore(self) -> int:
        """Go to the way chosen at the last look round, then along the corridor it leads to; look round again
        after a while or when stuck."""
        memory = self.memory
        here = memory.pose[:2]
        stuck = len(memory.trail) > 30 and np.linalg.norm(memory.trail[-30] - here) < 0.5
        limit = self.config.explore_rescan_m * (1.5 if memory.directive is not None else 1.0)
        if memory.explore_heading is None or np.linalg.norm(here - memory.explore_from) > limit or stuck:
            memory.scan_turns = BINS
            memory.panorama[:] = np.nan
            memory.trail.clear()
            return self._decide()
        if memory.explore_target is not None:
            offset = memory.explore_target - here
            distance = float(np.linalg.norm(offset))
            toward = math.atan2(offset[1], offset[0])
            if distance > 0.7 and self._free_now()[self._bin(toward)] != 0.0:
                return self._steer(toward, need=min(1.0, distance))
            memory.explore_target = None
        return self._steer(memory.explore_heading, need=1.0, explore=True)

    def _record_panorama(self, scan: np.ndarray) -> None:
        """Put the nearest obstacle of each degree round the agent (from the middle of the view) in the panorama."""
        memory = self.memory
        angle = np.degrees(np.arctan2(scan[:, 1], scan[:, 0]))
        middle = np.abs(angle) <= math.degrees(TURN_ANGLE) / 2 + 1.0
        world = memory.pose[:2] + scan[middle] @ _rotation(memory.pose[2]).T
        bins = np.round(angle[middle] + math.degrees(memory.pose[2])).astype(int) % 360
        memory.panorama[bins] = world

    def _choose_way(self) -> None:
        """After a look round: the heading (and a point to make for) of the open way that leads farthest into
        places not visited yet, doorways included; the freest heading if the panorama shows none."""
        memory, config = self.memory, self.config
        here = memory.pose[:2]
        points = memory.panorama[np.isfinite(memory.panorama[:, 0])] - here
        bearings = np.radians(np.arange(360.0))
        if len(points) < 30:
            free = np.nan_to_num(self._free_now(), nan=0.0)
            memory.explore_heading, memory.explore_target = float(np.argmax(free)) * TURN_ANGLE, None
            return
        c, s = np.cos(bearings)[:, None], np.sin(bearings)[:, None]
        along = points[None, :, 0] * c + points[None, :, 1] * s
        across = -points[None, :, 0] * s + points[None, :, 1] * c
        radius = config.body_radius
        hit = (np.abs(across) < radius) & (along > 0)
        free = np.where(hit, along - np.sqrt(np.maximum(radius**2 - across**2, 0.0)), config.max_depth).min(axis=1)
        window = np.stack([np.roll(free, k) for k in range(-10, 11)])
        peaks = np.flatnonzero((free >= window.max(axis=0) - 1e-6) & (free >= 1.5))
        if len(peaks) == 0:
            peaks = np.array([int(np.argmax(free))])
        reach = np.minimum(free[peaks] - 0.3, 5.0)
        targets = here + reach[:, None] * np.stack([np.cos(bearings[peaks]), np.sin(bearings[peaks])], axis=1)
        visited = np.array(memory.visited).reshape(-1, 2)
        novelty = np.sqrt(((targets[:, None] - visited[None]) ** 2).sum(axis=2)).min(axis=1) if len(visited) else 3.0
        score = np.minimum(free[peaks], 6.0) + 2.0 * np.minimum(novelty, 3.0)
        best = int(np.argmax(score))
        memory.explore_heading = float(bearings[peaks[best]])
        memory.explore_target = targets[best]

    def _steer(self, target: float, need: float = 1.0, explore: bool = False) -> int:
        """The action that heads towards world heading ``target`` round what blocks the way: towards the heading
        bin nearest it whose free distance is at least ``need`` (unknown bins are tried)."""
        memory = self.memory
        k0 = self._bin(memory.pose[2])
        free = self._free_now()
        headings = np.arange(BINS) * TURN_ANGLE
        gap = np.abs(np.angle(np.exp(1j * (headings - target))))
        unknown = np.isnan(free)
        known = np.nan_to_num(free, nan=0.0)
        feasible = unknown | (known >= need)
        cost = gap + np.where(feasible, 0.0, 10.0) + np.where(unknown, 0.05, 0.0)
        cost = cost + np.where(~unknown & (known < 2.0), 0.15, 0.0) - 0.01 * np.minimum(known, 5.0)
        cost[k0] -= 0.6 * TURN_ANGLE  # keep going rather than turn back and forth round a target between bins
        if not feasible.any():
            cost = -known
        k = int(np.argmin(cost))
        if explore and abs(_wrap(k * TURN_ANGLE - target)) > math.radians(20) and not unknown[k]:
            memory.explore_heading = k * TURN_ANGLE  # the corridor bends: follow it
        if k == k0:
            if known[k0] >= 0.1 or unknown[k0]:
                return Action.MOVE_FORWARD
            memory.free[k0] = 0.0
            k = int(np.argmin(np.where(np.arange(BINS) == k0, np.inf, cost)))
        turn = Action.TURN_LEFT if 0 < (k - k0) % BINS <= BINS // 2 else Action.TURN_RIGHT
        undo = {Action.TURN_LEFT: Action.TURN_RIGHT, Action.TURN_RIGHT: Action.TURN_LEFT}
        if memory.last_action == undo[turn] and (unknown[k0] or known[k0] >= 0.5) and abs(gap[k0]) < math.pi / 3:
            return Action.MOVE_FORWARD  # the target wavers between two bins: a step settles it
        return turn


def _merged(old: Sighting | None, new: Sighting, weight: float) -> Sighting:
    """``new`` averaged with the sightings of the same face before it (``old``), each weighted by its glyph's
    width in pixels (a larger glyph gives its face's place and facing more exactly)."""
    if old is None or np.linalg.norm(old.position - new.position) > 1.0:
        new.weight = weight
        return new
    total = old.weight + weight
    position = (old.weight * old.position + weight * new.position) / total
    facing = math.atan2(
        old.weight * math.sin(old.facing) + weight * math.sin(new.facing),
        old.weight * math.cos(old.facing) + weight * math.cos(new.facing),
    )
    return Sighting(position, facing, new.mount, new.arrow, new.step, total)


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
    steps = np.arange(low, reach + 1e-9, 0.1)
    candidates = sign.position + steps[:, None] * facing
    points = walls[np.isfinite(walls[:, 0])]
    points = points[np.abs(points - sign.position).max(axis=1) < reach + 4.0]
    if len(points) == 0:
        return sign.position + min(float(steps[len(steps) // 2]), high) * facing
    squared = (candidates**2).sum(axis=1)[:, None] + (points**2).sum(axis=1)[None] - 2.0 * candidates @ points.T
    clearance = np.sqrt(np.maximum(squared.min(axis=1), 0.0))
    # Away from the wall the clearance rises to a plateau (as high as the room is wide from the line): the
    # goal is the plateau's middle where a wall ends it (a room), its start where it does not (a corridor).
    rising = np.flatnonzero(np.diff(clearance) < 0.05)
    first = int(rising[0]) if len(rising) else len(clearance) - 1
    level, last = clearance[first], first
    while last + 1 < len(clearance) and abs(clearance[last + 1] - level) <= 0.08:
        last += 1
    closed = last + 1 < len(clearance) and clearance[last + 1] < level
    chosen = (first + last) // 2 if closed else first
    return sign.position + min(float(steps[chosen]), high) * facing
