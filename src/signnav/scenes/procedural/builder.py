"""Shared building blocks of the procedural floor plans: rectangles, walls with doors, places, obstacles.

Every procedural building is drawn from axis-aligned rectangles (``Box``: x0, y0, x1, y1 in metres). Open
rectangles (corridors, halls, open rooms) are separated by solid wall bands of thickness ``wall``; a door
opening is a short rectangle through such a band. The union of the open rectangles and the openings is the
floor plan's free space. Closed rooms are not free space: their doors are only drawn on the corridor wall.

A :class:`PlanBuilder` collects the structure, then is sealed (the free space is computed once), then takes
obstacles, each checked against the rules the rest of the pipeline relies on (clearance from walls, other
obstacles, doors and goals), and finally becomes a :class:`~signnav.scenes.floorplan.FloorPlan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from signnav.scenes.floorplan import Door, FloorPlan, Obstacle, Place, Region, Style
from signnav.scenes.procedural.boxes import INTO_ROOM, Box, RoomSlot, box_center, make_box, snap
from signnav.scenes.procedural.names import dedupe, unique_place_names

OBSTACLE_CLEARANCE_M = 1.2  # free gap kept between an obstacle and walls or other obstacles
GOAL_WALL_CLEARANCE_M = 0.6  # a goal's distance from walls and obstacle footprints, at least
GOAL_SPACING_M = 3.0  # distance between two goals, at least
GOAL_OBSTACLE_CLEARANCE_M = 1.0  # an obstacle's distance from any goal, at least
DOOR_OBSTACLE_CLEARANCE_M = 1.2  # an obstacle's distance from a door's centre, at least
OPENING_OVERLAP_M = 0.01  # a door opening reaches this far into the spaces it joins, so the union joins them
MARGIN_M = 1.0  # the finished plan's free space starts at (MARGIN_M, MARGIN_M)

HEIGHTS_M = {"bench": 0.45, "counter": 1.1, "planter": 0.9}  # pillars reach the ceiling; clutter says its own


@dataclass
class _PlaceRequest:
    base: str
    category: str
    position: tuple[float, float]
    region: int | None
    repeatable: bool
    search: Box | None


class PlanBuilder:
    """Collects the rectangles, doors, places and obstacles of one procedural storey.

    Use in three steps: structure (``add_region``, ``open_door``, ``close_door``, ``add_place``), then
    ``seal()`` (computes the free space and fixes the goals), then furniture (``add_obstacle``), then
    ``finish()``.
    """

    def __init__(self, wall: float, wall_height: float) -> None:
        self.wall = wall
        self.wall_height = wall_height
        self.regions: list[tuple[str, str, Box]] = []
        self.region_place: dict[int, int] = {}
        self.pieces: list[Box] = []
        self.doors: list[Door] = []
        self.closed_doors: list[Door] = []
        self.requests: list[_PlaceRequest] = []
        self.goals: list[tuple[float, float] | None] = []
        self.obstacles: list[Obstacle] = []
        self._obstacle_bounds: list[tuple[float, float, float, float]] = []
        self.free: Polygon | None = None
        self.hints: list[tuple[str, Box, str]] = []

    # ---- structure -------------------------------------------------------------------------------------
    def add_region(self, name: str, kind: str, box: Box) -> int:
        """Add an open rectangle (corridor, hall, open room) as a named region; returns its index."""
        self.regions.append((name, kind, box))
        self.pieces.append(box)
        return len(self.regions) - 1

    def hint(self, tag: str, box: Box, side: str = "") -> None:
        """Note a space for the furnishing step ("lobby", "gate" with the side it opens on, ...)."""
        self.hints.append((tag, box, side))

    def hinted(self, tag: str) -> list[tuple[Box, str]]:
        return [(box, side) for t, box, side in self.hints if t == tag]

    def open_door(self, box: Box, side: str, along: float, width: float) -> None:
        """Cut a door opening of ``width`` through the wall band on ``side`` of the room ``box``."""
        width = snap(width)
        t, e, h = self.wall, OPENING_OVERLAP_M, width / 2.0
        x0, y0, x1, y1 = box
        if side == "S":
            piece, centre = make_box(along - h, y0 - t - e, along + h, y0 + e), (along, y0 - t / 2)
        elif side == "N":
            piece, centre = make_box(along - h, y1 - e, along + h, y1 + t + e), (along, y1 + t / 2)
        elif side == "W":
            piece, centre = make_box(x0 - t - e, along - h, x0 + e, along + h), (x0 - t / 2, along)
        else:
            piece, centre = make_box(x1 - e, along - h, x1 + t + e, along + h), (x1 + t / 2, along)
        self.pieces.append(piece)
        self.doors.append(Door((snap(centre[0]), snap(centre[1])), width, INTO_ROOM[side], t))

    def close_door(self, box: Box, side: str, along: float, width: float) -> None:
        """Draw a closed door of ``width`` on the corridor face of the wall on ``side`` of the room
        ``box``."""
        t = self.wall
        x0, y0, x1, y1 = box
        faces = {"S": (along, y0 - t), "N": (along, y1 + t), "W": (x0 - t, along), "E": (x1 + t, along)}
        # The door's heading points out of the room, into the corridor.
        self.wall_door(faces[side], INTO_ROOM[side] + math.pi, width)

    def wall_door(self, position: tuple[float, float], heading: float, width: float) -> None:
        """Draw a closed door (lift, stair, entrance) whose centre is ``position`` on a wall face of the free
        space; ``heading`` points from the wall into the free space."""
        heading = math.atan2(math.sin(heading), math.cos(heading))
        self.closed_doors.append(
            Door((snap(position[0]), snap(position[1])), snap(width), heading, self.wall)
        )

    def open_room(
        self, slot: RoomSlot, name: str, kind: str, door_width: float, along: float | None = None
    ) -> int:
        """Make ``slot`` an open room with a door to its corridor; returns the region index."""
        index = self.add_region(name, kind, slot.box)
        a0, a1 = slot.along
        along = (a0 + a1) / 2.0 if along is None else along
        self.open_door(
            slot.box,
            slot.side,
            min(max(along, a0 + door_width / 2 + 0.3), a1 - door_width / 2 - 0.3),
            door_width,
        )
        return index

    def open_place_room(
        self, slot: RoomSlot, name: str, category: str, kind: str, door_width: float, repeatable: bool = False
    ) -> int:
        """Open ``slot`` as a region named after the place at its centre; returns the region index."""
        index = self.open_room(slot, name, kind, door_width)
        self.add_place(
            name,
            category,
            box_center(slot.box),
            index,
            repeatable=repeatable,
            search=slot.box,
            names_region=True,
        )
        return index

    def close_room(self, slot: RoomSlot, door_width: float, along_fraction: float) -> None:
        """Leave ``slot`` out of the free space; draw its door on the corridor wall."""
        a0, a1 = slot.along
        along = a0 + door_width / 2 + 0.3 + along_fraction * max(0.0, a1 - a0 - door_width - 0.6)
        self.close_door(slot.box, slot.side, along, door_width)

    def add_place(
        self,
        base: str,
        category: str,
        position: tuple[float, float],
        region: int | None = None,
        repeatable: bool = False,
        search: Box | None = None,
        names_region: bool = False,
    ) -> None:
        """Ask for a place; its goal is checked (and moved within ``search`` if needed) at ``seal()``.

        ``repeatable`` places ("Toilets", "Lifts") get a compass word when there are several of them;
        ``names_region`` gives the region the place's final name.
        """
        self.requests.append(_PlaceRequest(base, category, position, region, repeatable, search))
        if names_region and region is not None:
            self.region_place[region] = len(self.requests) - 1

    def free_area(self) -> float:
        """Area of the free space the structure would make (no obstacles); cheap enough to search with."""
        return float(shapely.union_all(_box_array(self.pieces)).area)

    # ---- seal: free space and goals ------------------------------------------------------------------------
    def seal(self) -> None:
        """Compute the free space (one connected part) and fix the goals of the requested places."""
        union = shapely.union_all(_box_array(self.pieces))
        parts = list(getattr(union, "geoms", [union]))
        # Keep the largest part should a generator ever leave something unreachable.
        self.free = max(parts, key=lambda p: p.area)
        self._goal_zone = self.free.buffer(-GOAL_WALL_CLEARANCE_M)
        self._obstacle_zone = self.free.buffer(-OBSTACLE_CLEARANCE_M)
        shapely.prepare(self._goal_zone)
        shapely.prepare(self._obstacle_zone)
        self.goals = []
        for request in self.requests:
            self.goals.append(self._find_goal(request.position, request.search))

    def _find_goal(self, position: tuple[float, float], search: Box | None) -> tuple[float, float] | None:
        """``position`` if it is a good goal (0.6 m from walls, 3 m from other goals), else the nearest good
        point of a 0.4 m grid over ``search``, else None."""
        xs, ys = np.array([position[0]]), np.array([position[1]])
        if search is not None:
            gx = np.arange(search[0] + GOAL_WALL_CLEARANCE_M, search[2] - GOAL_WALL_CLEARANCE_M + 1e-9, 0.4)
            gy = np.arange(search[1] + GOAL_WALL_CLEARANCE_M, search[3] - GOAL_WALL_CLEARANCE_M + 1e-9, 0.4)
            mx, my = np.meshgrid(gx, gy)
            order = np.argsort(np.hypot(mx - position[0], my - position[1]), axis=None, kind="stable")
            xs = np.concatenate([xs, mx.ravel()[order]])
            ys = np.concatenate([ys, my.ravel()[order]])
        ok = shapely.contains_xy(self._goal_zone, xs, ys)
        placed = np.array([g for g in self.goals if g is not None]).reshape(-1, 2)
        if len(placed):
            d = np.hypot(xs[:, None] - placed[None, :, 0], ys[:, None] - placed[None, :, 1]).min(axis=1)
            ok &= d >= GOAL_SPACING_M
        hits = np.flatnonzero(ok)
        return (snap(xs[hits[0]]), snap(ys[hits[0]])) if len(hits) else None

    # ---- furniture ---------------------------------------------------------------------------------------
    def add_obstacle(self, kind: str, polygon: Polygon, height: float) -> bool:
        """Add an obstacle if it keeps every passage open; returns whether it was added.

        It must lie 1.2 m inside the free space (so never in a door opening or a narrow corridor), 1.2 m from
        other obstacles, 1 m from every goal and 1.2 m from every door's centre.
        """
        bounds = polygon.bounds
        if not shapely.contains(self._obstacle_zone, polygon):
            return False
        if (
            self._obstacle_bounds
            and _box_gaps(np.array(self._obstacle_bounds), bounds).min() < OBSTACLE_CLEARANCE_M
        ):
            return False
        goals = np.array([(*g, *g) for g in self.goals if g is not None]).reshape(-1, 4)
        if len(goals) and _box_gaps(goals, bounds).min() < GOAL_OBSTACLE_CLEARANCE_M:
            return False
        doors = np.array([(*d.position, *d.position) for d in self.doors]).reshape(-1, 4)
        if len(doors) and _box_gaps(doors, bounds).min() < DOOR_OBSTACLE_CLEARANCE_M:
            return False
        self.obstacles.append(Obstacle(kind, polygon, height))
        self._obstacle_bounds.append(bounds)
        return True

    def add_rect_obstacle(
        self, kind: str, centre: tuple[float, float], size: tuple[float, float], height: float | None = None
    ) -> bool:
        """An axis-aligned rectangular obstacle (bench, counter, desk, square pillar)."""
        (cx, cy), (w, h) = centre, size
        poly = shapely.box(snap(cx - w / 2), snap(cy - h / 2), snap(cx + w / 2), snap(cy + h / 2))
        return self.add_obstacle(kind, poly, self._height(kind, height))

    def add_round_obstacle(
        self, kind: str, centre: tuple[float, float], radius: float, height: float | None = None
    ) -> bool:
        """A round obstacle (planter, round pillar), as a 16-sided polygon."""
        poly = shapely.Point(snap(centre[0]), snap(centre[1])).buffer(radius, quad_segs=4)
        return self.add_obstacle(kind, poly, self._height(kind, height))

    def _height(self, kind: str, height: float | None) -> float:
        if height is not None:
            return height
        return self.wall_height if kind == "pillar" else HEIGHTS_M[kind]

    # ---- finish ------------------------------------------------------------------------------------------
    def finish(self, name: str, kind: str, style: Style, metadata: dict) -> FloorPlan:
        """The floor plan, moved so that its free space starts at (1 m, 1 m)."""
        shift = _Shift(snap(MARGIN_M - self.free.bounds[0]), snap(MARGIN_M - self.free.bounds[1]))
        free = shift.geometry(self.free)
        place_names = unique_place_names(self.requests, self.goals, self.free.bounds)
        region_names = self._region_names(place_names)
        regions = []
        for index, (_, region_kind, box) in enumerate(self.regions):
            polygon = shift.geometry(shapely.box(*box))
            if free.intersection(polygon).area > 0.5 * polygon.area:
                regions.append(Region(region_names[index], region_kind, polygon))
        places = tuple(
            Place(
                place_names[i],
                r.category,
                shift.point(g),
                None if r.region is None else region_names[r.region],
            )
            for i, (r, g) in enumerate(zip(self.requests, self.goals, strict=True))
            if g is not None
        )
        near_free = free.buffer(0.05)
        shapely.prepare(near_free)

        def kept(doors: list[Door]) -> tuple[Door, ...]:
            moved = [shift.door(d) for d in doors]
            return tuple(d for d in moved if shapely.contains_xy(near_free, *d.position))

        return FloorPlan(
            name=name,
            kind=kind,
            free_space=MultiPolygon([free]),
            obstacles=tuple(Obstacle(o.kind, shift.geometry(o.polygon), o.height) for o in self.obstacles),
            regions=tuple(regions),
            places=places,
            doors=kept(self.doors),
            closed_doors=kept(self.closed_doors),
            wall_height=self.wall_height,
            style=style,
            metadata=metadata,
        )

    def _region_names(self, place_names: list[str]) -> list[str]:
        """Unique region names; a region named after its place takes the place's final name."""
        names = []
        for index, (base, _, _) in enumerate(self.regions):
            place = self.region_place.get(index)
            names.append(place_names[place] if place is not None and place_names[place] else base)
        return dedupe(names)


@dataclass(frozen=True)
class _Shift:
    """A translation by (dx, dy), applied to geometries, points and doors; millimetre precision."""

    dx: float
    dy: float

    def geometry(self, geometry: shapely.Geometry) -> shapely.Geometry:
        return shapely.set_precision(shapely.transform(geometry, lambda c: c + (self.dx, self.dy)), 0.001)

    def point(self, p: tuple[float, float]) -> tuple[float, float]:
        return (round(p[0] + self.dx, 3), round(p[1] + self.dy, 3))

    def door(self, d: Door) -> Door:
        return Door(self.point(d.position), d.width, d.heading, d.depth)


def _box_array(boxes: list[Box]) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return shapely.box(b[:, 0], b[:, 1], b[:, 2], b[:, 3])


def _box_gaps(boxes: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Distances between each row of ``boxes`` (N, 4) and ``box``; a lower bound for the shapes inside."""
    gx = np.maximum(0.0, np.maximum(boxes[:, 0] - box[2], box[0] - boxes[:, 2]))
    gy = np.maximum(0.0, np.maximum(boxes[:, 1] - box[3], box[1] - boxes[:, 3]))
    return np.hypot(gx, gy)
