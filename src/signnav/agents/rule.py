"""The rule-based baseline: read the arrow, walk to the sign's decision point, turn the way it points.

After the rule-based agent of "No Map No Problem" (Liang et al. 2020), as the paper uses it: no map, hand-made
rules that tie what a sign says to places remembered in the agent's own odometry frame. Per step it
(1) integrates its own actions into a pose (x, y, heading) whose origin is where the episode started, a
forward step counted short when the depth ahead shows that a wall stopped it; (2) turns the depth image into
a scan (the nearest obstacle in each column, between the floor and head height); (3) when a hint is shown,
reads its arrow by matching the binarised crop against the glyph templates of
:func:`signnav.scenes.textures.arrow_glyph`, and puts the sign face in the odometry frame from the depth
inside the hint box (its position and the direction it faces, and whether it hangs or is on a wall).

The rules, first that applies:

- an *arrival* mark is known: walk to the goal in front of it (1.5 m before a hanging mark, about half the
  free width before a wall one) and STOP there;
- an arrow is known: walk to the decision point the face stands at (in front of a wall face, beyond a
  hanging one), then turn to the face's approach heading plus the arrow's turn and follow the corridor that
  way; a nearer face read on the way replaces it, faces of a decision point already passed are ignored;
- a sign is seen that cannot be read yet (cut by the image border): walk towards it;
- nothing is known: at the start, turn a full circle looking for signs; then follow the most open way,
  not back the way the agent came, and look around again after a while or at a dead end.

Only the observation's ``rgb``-free keys are used: ``depth``, ``hint``, ``hint_box`` and ``hint_visible``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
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
TEMPLATE_SHIFTS = (-1, 0, 1)  # cells a template may be shifted by in x and y
TEMPLATE_SCALES = (0.9, 1.0, 1.1)
TEMPLATE_SHEARS = (-0.35, 0.0, 0.35)  # vertical shear of a glyph seen from the side



def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _rotate(vector: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


# -- reading the arrow ----------------------------------------------------------------------------------------


def glyph_mask(crop: np.ndarray) -> np.ndarray:
    """(h, w) float mask of the white glyph in a hint crop: bright and grey, unlike the green board."""
    crop = np.asarray(crop, dtype=np.float32)
    red = crop[..., 0]  # the board's red is 0 in any light, the glyph's is as bright as its other channels
    top = float(red.max())
    if top < 30.0:
        return np.zeros(red.shape, dtype=np.float32)
    return (red > 0.5 * top).astype(np.float32)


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


# -- what the depth shows -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RuleAgentConfig:
    """The rule agent's knobs: what it assumes of its body and camera, and its thresholds.

    Attributes:
        hfov_deg: the camera's horizontal field of view, degrees.
        camera_height_m: the camera's height above the floor.
        max_depth: the depth image's clipping distance.
        body_radius: half the width (m) the agent keeps free ahead of it (its radius and a margin).
        crop_margin: the fraction of the glyph's size the hint crop shows beyond each side of it.
        min_read_score: a template match below this is not trusted.
        hanging_goal_m: a hanging arrival mark hangs this far beyond its goal.
        wall_goal_range_m: (least, most) distance of a goal from its wall-mounted arrival mark.
        wall_turn_m: a wall face's decision point is this far in front of it.
        hanging_turn_m: a hanging face's decision point is this far beyond it.
        stop_radius: STOP when the estimated goal is this near.
        explore_rescan_m: without a sign, look around again after walking this far.
    """

    hfov_deg: float = 90.0
    camera_height_m: float = 1.25
    max_depth: float = 10.0
    body_radius: float = 0.25
    crop_margin: float = 0.1
    min_read_score: float = 0.5
    hanging_goal_m: float = 1.5
    wall_goal_range_m: tuple[float, float] = (1.15, 3.9)
    wall_turn_m: float = 1.4
    hanging_turn_m: float = 1.1
    stop_radius: float = 0.4
    explore_rescan_m: float = 8.0

    def __post_init__(self) -> None:
        if not 10.0 <= self.hfov_deg <= 170.0:
            raise ValueError(f"RuleAgentConfig.hfov_deg must be in [10, 170], got {self.hfov_deg}")
        if self.body_radius <= 0 or self.stop_radius <= 0:
            raise ValueError("RuleAgentConfig.body_radius and stop_radius must be positive")


class DepthGeometry:
    """Pixel rays of a depth image of shape (H, W): scans and sign faces in the agent's frame (x ahead, y left)."""

    def __init__(self, height: int, width: int, config: RuleAgentConfig) -> None:
        self.config = config
        self.width, self.height = width, height
        self.focal = (width / 2.0) / math.tan(math.radians(config.hfov_deg) / 2.0)
        self.right_slope = (np.arange(width) + 0.5 - width / 2.0) / self.focal
        self.up_slope = (height / 2.0 - (np.arange(height) + 0.5)) / self.focal
        self.rows = np.arange(0, height, 2)

    def scan(self, depth: np.ndarray) -> np.ndarray:
        """(W, 2) nearest obstacle point of each column (between 0.1 m and 1.8 m above the floor), agent frame;
        columns with none get a point at the clipping distance."""
        d = depth[self.rows]
        z = self.config.camera_height_m + d * self.up_slope[self.rows, None]
        blocked = (z > 0.1) & (z < 1.8)
        ahead = np.where(blocked, d, self.config.max_depth).min(axis=0)
        return np.stack([ahead, -ahead * self.right_slope], axis=1)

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
        d = np.median(depth[r0:r1, cols], axis=0).astype(np.float64)
        points = np.stack([d, -d * self.right_slope[cols]], axis=1)
        centre = points.mean(axis=0)
        if len(cols) >= 2 and float(np.ptp(points, axis=0).max()) > 1e-3:
            _, _, vt = np.linalg.svd(points - centre)
            normal = np.array([-vt[0, 1], vt[0, 0]])
            if normal @ centre > 0:  # face the camera
                normal = -normal
        else:
            normal = -centre / max(float(np.linalg.norm(centre)), 1e-6)
        return centre, math.atan2(normal[1], normal[0]), self._mount(depth, cols, r0, r1, points, normal)

    def _mount(self, depth, cols, r0, r1, points, normal) -> str:
        """"wall" when the depth beside the glyph lies on the face's plane, "hanging" when it is beyond it."""
        span = max(2, int(math.ceil(0.8 * len(cols))))
        on_plane = 0
        for col in (int(cols[0]) - span, int(cols[-1]) + span):
            if not 0 <= col < self.width:
                continue
            d = float(np.median(depth[r0:r1, col]))
            point = np.array([d, -d * self.right_slope[col]])
            if abs(float((point - points.mean(axis=0)) @ normal)) < 0.12:
                on_plane += 1
        return "wall" if on_plane else "hanging"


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


@dataclass
class Sighting:
    """A sign face as the agent last saw it, in its odometry frame."""

    position: np.ndarray
    facing: float
    mount: str
    arrow: str | None
    step: int
    free_width: float = math.inf


@dataclass
class Directive:
    """What an arrow said: turn to ``heading`` at ``turn_point`` (odometry frame)."""

    sign: Sighting
    turn_point: np.ndarray
    heading: float
    passed: bool = False


@dataclass
class _Memory:
    """All the agent keeps between steps; poses and points in its odometry frame."""

    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))
    step: int = 0
    last_action: int | None = None
    last_ahead: float | None = None
    free: np.ndarray = field(default_factory=lambda: np.full(BINS, np.nan))  # free distance per heading bin
    free_offset: np.ndarray = field(default_factory=lambda: np.full(BINS, 99))  # |bin offset| it was seen at
    free_at: np.ndarray = field(default_factory=lambda: np.zeros((BINS, 2)))  # where it was seen from
    trail: list[np.ndarray] = field(default_factory=list)  # positions, one per step
    scan_turns: int = 0
    arrival: Sighting | None = None
    directive: Directive | None = None
    passed: list[Directive] = field(default_factory=list)
    unread: Sighting | None = None
    explore_heading: float | None = None
    explore_from: np.ndarray = field(default_factory=lambda: np.zeros(2))


@register_agent("rule")
class RuleAgent:
    """The rule-based baseline (Liang et al. 2020, as the SignNav paper runs it); see the module docstring."""

    privileged = False

    def __init__(self, config: RuleAgentConfig | None = None, **overrides: Any) -> None:
        base = config or RuleAgentConfig()
        self.config = RuleAgentConfig(**{**base.__dict__, **overrides}) if overrides else base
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
        h, w = depth.shape
        ahead = float(np.median(depth[h // 2 - 2 : h // 2 + 2, w // 2 - 3 : w // 2 + 3]))
        self._integrate(ahead)
        self._measure_free(scan)
        if int(observation["hint_visible"]):
            self._see(observation, depth, scan)
        action = self._decide()
        memory.last_action, memory.last_ahead = action, ahead
        memory.trail.append(memory.pose[:2].copy())
        memory.step += 1
        return int(action)

    # -- odometry and memory ----------------------------------------------------------------------------------

    def _integrate(self, ahead: float) -> None:
        memory = self.memory
        x, y, heading = memory.pose
        if memory.last_action == Action.TURN_LEFT:
            heading = _wrap(heading + TURN_ANGLE)
        elif memory.last_action == Action.TURN_RIGHT:
            heading = _wrap(heading - TURN_ANGLE)
        elif memory.last_action == Action.MOVE_FORWARD:
            moved = FORWARD_STEP_M
            limit = self.config.max_depth - 0.05
            if memory.last_ahead is not None and memory.last_ahead < limit and ahead < limit:
                moved = min(FORWARD_STEP_M, max(0.0, memory.last_ahead - ahead))  # a wall stopped it short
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
        moved = np.linalg.norm(memory.free_at - memory.pose[:2], axis=1)
        free = memory.free - moved
        return np.where(moved > 0.6, np.nan, free)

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
        arrow, score = (None, 0.0) if clipped else read_arrow(observation["hint"], config.crop_margin)
        if score < config.min_read_score:
            arrow = None
        sighting = Sighting(self._to_world(centre), _wrap(facing + memory.pose[2]), mount, arrow, memory.step)
        if arrow is None:
            memory.unread = sighting
        elif arrow == "arrival":
            sighting.free_width = _free_width(scan, centre, facing)
            old = memory.arrival
            if old is not None and np.linalg.norm(old.position - sighting.position) < 1.0:
                sighting.free_width = min(sighting.free_width, old.free_width)
            memory.arrival = sighting
        else:
            self._follow(sighting)

    def _follow(self, sign: Sighting) -> None:
        """Take an arrow's directive, unless it is of a decision point passed or farther than the one ahead."""
        memory, config = self.memory, self.config
        heading_in = _wrap(sign.facing + math.pi)
        facing = np.array([math.cos(sign.facing), math.sin(sign.facing)])
        here = memory.pose[:2]
        if sign.arrow == "back":
            point = here.copy()
        elif sign.mount == "wall":
            point = sign.position + config.wall_turn_m * facing
        else:
            point = sign.position - config.hanging_turn_m * facing
        new = Directive(sign, point, _wrap(heading_in + math.radians(ARROW_TURN_DEG[sign.arrow or "straight"])))
        for old in memory.passed:
            if np.linalg.norm(old.sign.position - sign.position) < 2.0:
                return  # a face of a decision point already passed
        current = memory.directive
        if current is not None and not current.passed:
            same = np.linalg.norm(current.sign.position - sign.position) < 1.0
            if not same and np.linalg.norm(point - here) > np.linalg.norm(current.turn_point - here) + 0.5:
                return  # a farther decision point: the nearer one comes first
        memory.directive = new

    # -- deciding -------------------------------------------------------------------------------------------

    def _decide(self) -> int:
        memory, config = self.memory, self.config
        here, heading = memory.pose[:2], memory.pose[2]
        if memory.arrival is not None:
            goal = _arrival_goal(memory.arrival, config)
            offset = goal - here
            distance = float(np.linalg.norm(offset))
            bearing = _wrap(math.atan2(offset[1], offset[0]) - heading)
            if distance < config.stop_radius or (distance < 0.8 and abs(bearing) > math.radians(60)):
                return Action.STOP
            return self._steer(heading + bearing, need=min(1.0, distance))
        if memory.scan_turns > 0:
            memory.scan_turns -= 1
            if memory.scan_turns == 0:
                memory.explore_heading = self._most_open()
                memory.explore_from = here.copy()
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
            else:
                return self._steer(toward, need=min(1.0, distance))
        if directive is None and memory.unread is not None and memory.step - memory.unread.step < 40:
            offset = memory.unread.position - here
            if np.linalg.norm(offset) > 1.5:
                return self._steer(math.atan2(offset[1], offset[0]), need=1.0)
        return self._explore()

    def _explore(self) -> int:
        """Follow ``explore_heading`` along the corridor; look around after a while or when stuck."""
        memory = self.memory
        here = memory.pose[:2]
        stuck = len(memory.trail) > 30 and np.linalg.norm(memory.trail[-30] - here) < 0.5
        far = np.linalg.norm(here - memory.explore_from) > self.config.explore_rescan_m
        if memory.explore_heading is None or (far and memory.directive is None) or stuck:
            memory.scan_turns = BINS
            memory.trail.clear()
            return self._decide()
        return self._steer(memory.explore_heading, need=1.0, explore=True)

    def _most_open(self) -> float:
        """The heading of the freest direction, not back towards where the agent came from."""
        memory = self.memory
        here = memory.pose[:2]
        free = np.nan_to_num(self._free_now(), nan=0.0)
        headings = np.arange(BINS) * TURN_ANGLE
        if np.linalg.norm(here - memory.explore_from) > 0.5:
            back = memory.explore_from - here
            came = math.atan2(back[1], back[0])
            free = free * np.where(np.abs(np.angle(np.exp(1j * (headings - came)))) < math.radians(60), 0.3, 1.0)
        return float(headings[int(np.argmax(free))])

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
        turn = (k - k0) % BINS
        return Action.TURN_LEFT if 0 < turn <= BINS // 2 else Action.TURN_RIGHT


def _free_width(scan: np.ndarray, centre: np.ndarray, facing: float) -> float:
    """Free width (m) across a wall face's normal, in front of it, from the scan (agent frame); inf if unseen."""
    normal = np.array([math.cos(facing), math.sin(facing)])
    along_wall = np.array([-normal[1], normal[0]])
    rel = scan - centre
    out, side = rel @ normal, rel @ along_wall
    near = (out > 0.4) & (out < 4.0)
    left, right = side[near & (side > 0.3)], side[near & (side < -0.3)]
    if len(left) == 0 or len(right) == 0:
        return math.inf
    return float(left.min() - right.max())


def _arrival_goal(sign: Sighting, config: RuleAgentConfig) -> np.ndarray:
    """Where the goal is, in front of an arrival mark: 1.5 m before a hanging one, half the free width (within
    the range the signage puts goals) before a wall one."""
    if sign.mount == "hanging":
        distance = config.hanging_goal_m
    else:
        low, high = config.wall_goal_range_m
        distance = float(np.clip(0.5 * sign.free_width, low, high))
    return sign.position + distance * np.array([math.cos(sign.facing), math.sin(sign.facing)])
