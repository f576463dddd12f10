"""The rule agent's state machine: odometry, what it remembers of the signs it sees, and the rules that pick
each action (see the :mod:`signnav.agents.rule` docstring)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from signnav.agents.rule.arrows import ARROW_TURN_DEG, read_arrow
from signnav.agents.rule.config import RuleAgentConfig
from signnav.agents.rule.geometry import (
    DepthGeometry,
    arrival_goal,
    detour_point,
    free_distances,
    rotate_vector,
    rotation_matrix,
    wrap_heading,
)
from signnav.agents.rule.memory import BINS, WALL_POINTS, WALL_SCANS, Directive, Memory, Sighting
from signnav.errors import SignnavError
from signnav.geometry import FORWARD_STEP_M, TURN_ANGLE, Action
from signnav.observation import depth_thumbnail, held_still

VIEW_BINS = (-2, -1, 0, 1, 2)  # the heading bins (relative) whose free distance one depth image measures


class RuleAgent:
    """The rule-based baseline (Liang et al. 2020, as the SignNav paper runs it); see the package
    docstring."""

    privileged = False

    def __init__(self, config: RuleAgentConfig | None = None, **overrides: Any) -> None:
        base = config or RuleAgentConfig()
        try:
            self.config = replace(base, **overrides) if overrides else base
        except (TypeError, ValueError) as error:  # an option it does not have, or a bad value of one
            raise SignnavError(f"rule agent: {error}") from None
        self._geometry: DepthGeometry | None = None
        self.memory = Memory()
        self.destination = ""

    def reset(self, destination: str, seed: int | None = None) -> None:
        self.destination = destination  # unused: the hint is already for it
        self.memory = Memory(scan_turns=BINS)

    def act(self, observation: dict[str, Any]) -> int:
        depth = np.asarray(observation["depth"], dtype=np.float32)
        depth = depth[..., 0] if depth.ndim == 3 else depth
        if self._geometry is None or (self._geometry.height, self._geometry.width) != depth.shape:
            self._geometry = DepthGeometry(depth.shape[0], depth.shape[1], self.config)
        memory = self.memory
        scan = self._geometry.scan(depth)
        coarse = depth_thumbnail(depth)
        stuck = held_still(coarse, memory.last_depth)
        self._integrate(stuck)
        walls = self._geometry.scan(depth, low=1.0, every=max(1, depth.shape[1] // WALL_POINTS))[:WALL_POINTS]
        every = max(1, depth.shape[1] // WALL_POINTS)
        rotation = rotation_matrix(memory.pose[2]).T
        memory.walls[memory.step % WALL_SCANS, : len(walls)] = memory.pose[:2] + walls @ rotation
        body = scan[::every][:WALL_POINTS]
        memory.obstacles[memory.step % WALL_SCANS, : len(body)] = memory.pose[:2] + body @ rotation
        # How far a forward step can go before the body meets what the depth shows: a step is counted that
        # long.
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

    def executed(self, action: int) -> None:
        """Tell the agent that ``action``, not the one :meth:`act` returned, was carried out (a safety layer
        or another controller chose it), so that its odometry counts the action taken. Only the odometry:
        its plans (a look round under way, a directive's patience, the turns of a room search) go on
        counting the steps as its own, so a controller that drives it part of the time should start a new
        look round (:meth:`look_round`) when it hands the robot back."""
        self.memory.last_action = Action(action)

    def look_round(self) -> None:
        """Look round from the next step on: a full turn in place that records the obstacles round about,
        then the way to explore from here (as after ``explore_rescan_m`` or when stuck)."""
        memory = self.memory
        memory.scan_turns = BINS
        memory.panorama[:] = np.nan
        memory.trail.clear()

    # -- odometry and memory ---------------------------------------------------------------------------------

    def _integrate(self, stuck: bool) -> None:
        """Dead reckoning of the last action; a forward step counts as long as the way ahead was free, and as
        nothing when the depth image has not changed (something beside the agent, out of view, held it)."""
        memory = self.memory
        x, y, heading = memory.pose
        if memory.last_action == Action.TURN_LEFT:
            heading = wrap_heading(heading + TURN_ANGLE)
        elif memory.last_action == Action.TURN_RIGHT:
            heading = wrap_heading(heading - TURN_ANGLE)
        elif memory.last_action == Action.MOVE_FORWARD:
            moved = min(
                FORWARD_STEP_M, memory.last_ahead if memory.last_ahead is not None else FORWARD_STEP_M
            )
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
        return np.array([x, y]) + rotate_vector(point, heading)

    def _see(self, observation: dict[str, Any], depth: np.ndarray, scan: np.ndarray) -> None:
        geometry, memory, config = self._geometry, self.memory, self.config
        assert geometry is not None
        feature = np.asarray(observation["hint_box"], dtype=np.float64)
        box = feature[:4] * [geometry.width, geometry.height, geometry.width, geometry.height]
        face = geometry.sign_face(depth, box)
        if face is None:
            return
        centre, facing, mount = face
        clipped = (
            box[0] <= 0.5
            or box[1] <= 0.5
            or box[2] >= geometry.width - 0.5
            or box[3] >= geometry.height - 0.5
        )
        arrow, score = read_arrow(observation["hint"], config.crop_margin)
        # A glyph the border cuts is stretched over the whole crop: only the ring of an arrival mark survives
        # that.
        if score < config.min_read_score or (
            clipped and (arrow != "arrival" or score < config.min_clipped_read_score)
        ):
            arrow = None
        # A face seen far from its normal is turned to another approach: where its arrow leads from the
        # decision point, the agent's own way (across an open hall) need not go through it.
        off_normal = abs(wrap_heading(math.atan2(-centre[1], -centre[0]) - facing))
        if arrow not in (None, "arrival") and off_normal > math.radians(config.max_reading_angle_deg):
            arrow = None
        sighting = Sighting(
            self._to_world(centre), wrap_heading(facing + memory.pose[2]), mount, arrow, memory.step
        )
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
        """Take an arrow's directive, unless it is of a decision point passed or farther than the one
        ahead."""
        memory, config = self.memory, self.config
        heading_in = wrap_heading(sign.facing + math.pi)
        facing = np.array([math.cos(sign.facing), math.sin(sign.facing)])
        here = memory.pose[:2]
        if sign.mount == "wall":
            point = sign.position + config.wall_turn_m * facing
        else:
            point = sign.position - config.hanging_turn_m * facing
        new = Directive(
            sign, point, wrap_heading(heading_in + math.radians(ARROW_TURN_DEG[sign.arrow or "straight"]))
        )
        seen_from = here - sign.position
        if sign.arrow == "back" and seen_from @ facing > math.cos(math.radians(35)) * np.linalg.norm(
            seen_from
        ):
            new.turn_point = here.copy()  # on the face's own approach: turn round here, not at the junction
        else:  # make for the way out, not the middle: cut the corner as a walker does
            new.turn_point = point + config.corner_cut_m * np.array(
                [math.cos(new.heading), math.sin(new.heading)]
            )
        for old in memory.passed:
            if np.linalg.norm(old.sign.position - sign.position) < 2.0:
                return  # a face of a decision point already passed
        current = memory.directive
        if _between_backs(current, new):
            return  # the goal is between this face and the last one that turned the agent round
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
            if distance < directive.closest - 0.25:
                directive.closest, directive.closest_step = distance, memory.step
            # No nearer for a while, or not moving (a wall between, the point inside furniture, or two
            # sightings that take turns): turn from here.
            patience = self.config.give_up_steps
            still = len(memory.trail) > patience and np.linalg.norm(memory.trail[-patience] - here) < 0.5
            gave_up = still or memory.step - directive.closest_step > patience
            if distance < 0.6 or (distance < 1.6 and blocked) or gave_up:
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
        """Make for the goal in front of an arrival mark, looking round a wall mark's room first; STOP
        there."""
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
        bearing = wrap_heading(math.atan2(offset[1], offset[0]) - heading)
        if mark.mount == "wall" and not looked and distance < 1.0:
            memory.room_turns = BINS
            return self._arrive(mark)
        if distance < config.stop_radius or (
            distance < 2 * config.stop_radius and abs(bearing) > math.radians(45)
        ):
            return Action.STOP
        return self._steer_round(memory.goal, distance)

    def _steer_round(self, goal: np.ndarray, distance: float) -> int:
        """Steer to ``goal``; when that has brought the agent no nearer for a while (something stands
        between), make for a point on the way round what it has seen, planned over its recent scans."""
        memory, config = self.memory, self.config
        here = memory.pose[:2]
        if distance < memory.goal_closest - 0.25:
            memory.goal_closest, memory.goal_closest_step = distance, memory.step
        elif memory.detour is None and memory.step - memory.goal_closest_step > config.detour_steps:
            memory.detour = detour_point(memory.obstacles.reshape(-1, 2), here, goal, config.body_radius)
            memory.goal_closest_step = memory.step  # give the detour as long before trying another
        if memory.detour is not None:
            offset = memory.detour - here
            if np.linalg.norm(offset) > 0.4 and memory.step - memory.goal_closest_step < config.detour_steps:
                return self._steer(math.atan2(offset[1], offset[0]), need=0.5)
            memory.detour = None
        offset = goal - here
        return self._steer(math.atan2(offset[1], offset[0]), need=min(1.0, distance))

    def _explore(self) -> int:
        """Go to the way chosen at the last look round, then along the corridor it leads to; look round again
        after a while or when stuck."""
        memory = self.memory
        here = memory.pose[:2]
        stuck = len(memory.trail) > 30 and np.linalg.norm(memory.trail[-30] - here) < 0.5
        limit = self.config.explore_rescan_m * (1.5 if memory.directive is not None else 1.0)
        if memory.explore_heading is None or np.linalg.norm(here - memory.explore_from) > limit or stuck:
            self.look_round()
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
        """Put the nearest obstacle of each degree round the agent (from the middle of the view) in the
        panorama."""
        memory = self.memory
        angle = np.degrees(np.arctan2(scan[:, 1], scan[:, 0]))
        middle = np.abs(angle) <= math.degrees(TURN_ANGLE) / 2 + 1.0
        world = memory.pose[:2] + scan[middle] @ rotation_matrix(memory.pose[2]).T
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
        free = free_distances(points, bearings, config.body_radius, config.max_depth)
        window = np.stack([np.roll(free, k) for k in range(-10, 11)])
        peaks = np.flatnonzero((free >= window.max(axis=0) - 1e-6) & (free >= 1.5))
        if len(peaks) == 0:
            peaks = np.array([int(np.argmax(free))])
        reach = np.minimum(free[peaks] - 0.3, 5.0)
        targets = here + reach[:, None] * np.stack([np.cos(bearings[peaks]), np.sin(bearings[peaks])], axis=1)
        visited = np.array(memory.visited).reshape(-1, 2)
        novelty = (
            np.sqrt(((targets[:, None] - visited[None]) ** 2).sum(axis=2)).min(axis=1)
            if len(visited)
            else 3.0
        )
        # A way as wide as a corridor leads on to decision points (and their signs); a doorway, into a room.
        wide = free_distances(points, bearings[peaks], config.corridor_radius_m, config.max_depth)
        score = (
            np.minimum(free[peaks], 6.0)
            + config.novelty_weight * np.minimum(novelty, 3.0)
            + config.corridor_weight * np.minimum(wide, 6.0)
        )
        if memory.directive is not None and memory.directive.passed:  # on along the last arrow's way
            score = score + config.arrow_prior * np.cos(bearings[peaks] - memory.directive.heading)
        best = int(np.argmax(score))
        memory.explore_heading = float(bearings[peaks[best]])
        memory.explore_target = targets[best]

    def _steer(self, target: float, need: float = 1.0, explore: bool = False) -> int:
        """The action that heads towards world heading ``target`` round what blocks the way: towards the
        heading bin nearest it whose free distance is at least ``need`` (unknown bins are tried)."""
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
        if explore and abs(wrap_heading(k * TURN_ANGLE - target)) > math.radians(20) and not unknown[k]:
            memory.explore_heading = k * TURN_ANGLE  # the corridor bends: follow it
        if k == k0:
            if known[k0] >= 0.1 or unknown[k0]:
                return Action.MOVE_FORWARD
            memory.free[k0] = 0.0
            k = int(np.argmin(np.where(np.arange(BINS) == k0, np.inf, cost)))
        turn = Action.TURN_LEFT if 0 < (k - k0) % BINS <= BINS // 2 else Action.TURN_RIGHT
        undo = {Action.TURN_LEFT: Action.TURN_RIGHT, Action.TURN_RIGHT: Action.TURN_LEFT}
        if (
            memory.last_action == undo[turn]
            and (unknown[k0] or known[k0] >= 0.5)
            and abs(gap[k0]) < math.pi / 3
        ):
            return Action.MOVE_FORWARD  # the target wavers between two bins: a step settles it
        return turn


def _between_backs(current: Directive | None, new: Directive) -> bool:
    """Whether ``new``, a "back", would turn the agent round again after a "back" of another face just
    turned it round: both say the goal is behind, so it is between them (its arrival mark, one-sided, turned
    away from where the agent first came), and the agent keeps on towards the first face, looking for it."""
    return (
        current is not None
        and current.passed
        and current.sign.arrow == "back"
        and new.sign.arrow == "back"
        and np.linalg.norm(current.sign.position - new.sign.position) > 2.0
        and abs(wrap_heading(new.heading - current.heading)) > math.radians(135)
    )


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
