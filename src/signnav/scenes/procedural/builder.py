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
from collections import Counter
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from signnav.scenes.floorplan import Door, FloorPlan, Obstacle, Place, Region

Box = tuple[float, float, float, float]

OBSTACLE_CLEARANCE_M = 1.2  # free gap kept between an obstacle and walls or other obstacles
GOAL_WALL_CLEARANCE_M = 0.6  # a goal's distance from walls and obstacle footprints, at least
GOAL_SPACING_M = 3.0  # distance between two goals, at least
GOAL_OBSTACLE_CLEARANCE_M = 1.0  # an obstacle's distance from any goal, at least
DOOR_OBSTACLE_CLEARANCE_M = 1.2  # an obstacle's distance from a door's centre, at least
OPENING_OVERLAP_M = 0.01  # a door opening reaches this far into the spaces it joins, so the union joins them
MARGIN_M = 1.0  # the finished plan's free space starts at (MARGIN_M, MARGIN_M)

HEIGHTS_M = {"bench": 0.45, "counter": 1.1, "planter": 0.9, "desk": 0.75, "table": 0.75, "shelf": 1.6}

# Heading across a door opening (corridor into room) for a room whose door is in its wall on this side.
_INTO_ROOM = {"S": math.pi / 2, "N": -math.pi / 2, "W": 0.0, "E": math.pi}


def snap(value: float) -> float:
    """Round a coordinate to the centimetre, so that shared edges of rectangles coincide exactly."""
    return round(float(value), 2)


def make_box(x0: float, y0: float, x1: float, y1: float) -> Box:
    """An ordered, snapped rectangle."""
    return (snap(min(x0, x1)), snap(min(y0, y1)), snap(max(x0, x1)), snap(max(y0, y1)))


def box_center(box: Box) -> tuple[float, float]:
    return ((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0)


def box_size(box: Box) -> tuple[float, float]:
    return (box[2] - box[0], box[3] - box[1])


def merge_boxes(boxes: list[Box]) -> Box:
    """The bounding rectangle of several rectangles (neighbouring rooms merged into one)."""
    return make_box(min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes),
                    max(b[3] for b in boxes))


def shrink(box: Box, margin: float) -> Box:
    return (box[0] + margin, box[1] + margin, box[2] - margin, box[3] - margin)


@dataclass
class RoomSlot:
    """A room of a row along a corridor.

    Attributes:
        box: the room's floor.
        side: the room's wall that faces the corridor ("N", "E", "S" or "W"); its door is in that wall.
        segment: index of the run of rooms between two breaks (cross corridors, halls); neighbours in one
            segment may be merged into a larger room.
    """

    box: Box
    side: str
    segment: int

    @property
    def along(self) -> tuple[float, float]:
        """The extent of the door wall along the corridor."""
        return (self.box[0], self.box[2]) if self.side in "NS" else (self.box[1], self.box[3])


def split_span(length: float, wall: float, rng: np.random.Generator, w_min: float, w_max: float) -> list[float]:
    """Widths of rooms that fill ``length`` exactly, with a wall of thickness ``wall`` between neighbours."""
    widths: list[float] = []
    remaining = length
    while remaining >= w_min:
        width = snap(rng.uniform(w_min, w_max))
        if remaining - width - wall < w_min:
            width = remaining
        widths.append(width)
        remaining -= width + wall
    return widths


def room_row(start: float, end: float, face: float, depth: float, side: str, wall: float,
             rng: np.random.Generator, widths: tuple[float, float], segment: int) -> list[RoomSlot]:
    """Rooms along a corridor face, from ``start`` to ``end`` along it.

    Args:
        face: the corridor's wall face (a y for "N"/"S" rows, an x for "E"/"W" rows).
        side: the rooms' door wall: "S" puts the rooms north of the face, "N" south, "W" east, "E" west.
        wall: thickness of the wall band between the corridor and the rooms, and between rooms.
    """
    slots = []
    position = start
    for width in split_span(end - start, wall, rng, *widths):
        a, b = position, position + width
        near = face + wall if side in "SW" else face - wall
        far = near + depth if side in "SW" else near - depth
        box = make_box(a, near, b, far) if side in "NS" else make_box(near, a, far, b)
        slots.append(RoomSlot(box, side, segment))
        position = b + wall
    return slots


def spread_picks(points: np.ndarray, wanted: int, rng: np.random.Generator, avoid: np.ndarray | None = None) -> list[int]:
    """Indices of up to ``wanted`` of ``points`` (N, 2), each far from those picked before and from ``avoid``.

    Farthest-point sampling with a random weight per point, so that the picks spread over the building but
    differ between buildings.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(points) == 0 or wanted <= 0:
        return []
    weights = rng.uniform(0.7, 1.0, len(points))
    avoid = np.zeros((0, 2)) if avoid is None else np.asarray(avoid, dtype=np.float64).reshape(-1, 2)
    nearest = np.full(len(points), 1e9)
    for p in avoid:
        nearest = np.minimum(nearest, np.hypot(*(points - p).T))
    picks: list[int] = []
    for _ in range(min(wanted, len(points))):
        i = int(np.argmax(nearest * weights))
        picks.append(i)
        nearest = np.minimum(nearest, np.hypot(*(points - points[i]).T))
        nearest[i] = -1.0
    return picks


def spread_mix(counts: dict[str, int], rng: np.random.Generator) -> list[str]:
    """A sequence holding each key ``counts[key]`` times, each key spread evenly along it (random phases)."""
    keyed = []
    for name, count in counts.items():
        phase = rng.random()
        keyed += [((j + phase) / count, rng.random(), name) for j in range(count)]
    return [name for _, _, name in sorted(keyed)]


def compass_name(position: tuple[float, float], bounds: tuple[float, float, float, float]) -> str:
    """"North", "South East", "Central"... for a point, relative to the middle of ``bounds``."""
    cx, cy = (bounds[0] + bounds[2]) / 2.0, (bounds[1] + bounds[3]) / 2.0
    dx = (position[0] - cx) / max((bounds[2] - bounds[0]) / 2.0, 1e-6)
    dy = (position[1] - cy) / max((bounds[3] - bounds[1]) / 2.0, 1e-6)
    if math.hypot(dx, dy) < 0.25:
        return "Central"
    sector = int(round(math.atan2(dy, dx) / (math.pi / 4))) % 8
    return ("East", "North East", "North", "North West", "West", "South West", "South", "South East")[sector]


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

    def add_piece(self, box: Box) -> None:
        """Add free space that is part of no region (a wide opening through a wall band)."""
        self.pieces.append(box)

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
        self.doors.append(Door((snap(centre[0]), snap(centre[1])), width, _INTO_ROOM[side], t))

    def close_door(self, box: Box, side: str, along: float, width: float) -> None:
        """Draw a closed door of ``width`` on the corridor face of the wall on ``side`` of the room ``box``."""
        t = self.wall
        x0, y0, x1, y1 = box
        centre = {"S": (along, y0 - t), "N": (along, y1 + t), "W": (x0 - t, along), "E": (x1 + t, along)}[side]
        self.wall_door(centre, _INTO_ROOM[side] + math.pi, width)  # pointing out of the room, into the corridor

    def wall_door(self, position: tuple[float, float], heading: float, width: float) -> None:
        """Draw a closed door (lift, stair, entrance) whose centre is ``position`` on a wall face of the free
        space; ``heading`` points from the wall into the free space."""
        heading = math.atan2(math.sin(heading), math.cos(heading))
        self.closed_doors.append(Door((snap(position[0]), snap(position[1])), snap(width), heading, self.wall))

    def open_room(self, slot: RoomSlot, name: str, kind: str, door_width: float, along: float | None = None) -> int:
        """Make ``slot`` an open room with a door to its corridor; returns the region index."""
        index = self.add_region(name, kind, slot.box)
        a0, a1 = slot.along
        along = (a0 + a1) / 2.0 if along is None else along
        self.open_door(slot.box, slot.side, min(max(along, a0 + door_width / 2 + 0.3), a1 - door_width / 2 - 0.3),
                       door_width)
        return index

    def open_place_room(self, slot: RoomSlot, name: str, category: str, kind: str, door_width: float,
                        repeatable: bool = False) -> int:
        """Open ``slot`` as a region named after the place at its centre; returns the region index."""
        index = self.open_room(slot, name, kind, door_width)
        self.add_place(name, category, box_center(slot.box), index, repeatable=repeatable, search=slot.box,
                       names_region=True)
        return index

    def close_room(self, slot: RoomSlot, door_width: float, along_fraction: float) -> None:
        """Leave ``slot`` out of the free space; draw its door on the corridor wall."""
        a0, a1 = slot.along
        along = a0 + door_width / 2 + 0.3 + along_fraction * max(0.0, a1 - a0 - door_width - 0.6)
        self.close_door(slot.box, slot.side, along, door_width)

    def add_place(self, base: str, category: str, position: tuple[float, float], region: int | None = None,
                  repeatable: bool = False, search: Box | None = None, names_region: bool = False) -> None:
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
        if self._obstacle_bounds and _box_gaps(np.array(self._obstacle_bounds), bounds).min() < OBSTACLE_CLEARANCE_M:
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

    def add_rect_obstacle(self, kind: str, centre: tuple[float, float], size: tuple[float, float],
                          height: float | None = None) -> bool:
        """An axis-aligned rectangular obstacle (bench, counter, desk, square pillar)."""
        (cx, cy), (w, h) = centre, size
        poly = shapely.box(snap(cx - w / 2), snap(cy - h / 2), snap(cx + w / 2), snap(cy + h / 2))
        return self.add_obstacle(kind, poly, self._height(kind, height))

    def add_round_obstacle(self, kind: str, centre: tuple[float, float], radius: float,
                           height: float | None = None) -> bool:
        """A round obstacle (planter, round pillar), as a 16-sided polygon."""
        poly = shapely.Point(snap(centre[0]), snap(centre[1])).buffer(radius, quad_segs=4)
        return self.add_obstacle(kind, poly, self._height(kind, height))

    def _height(self, kind: str, height: float | None) -> float:
        if height is not None:
            return height
        return self.wall_height if kind == "pillar" else HEIGHTS_M[kind]

    # ---- finish ------------------------------------------------------------------------------------------
    def finish(self, name: str, kind: str, style, metadata: dict) -> FloorPlan:
        """The floor plan, moved so that its free space starts at (1 m, 1 m)."""
        x0, y0, _, _ = self.free.bounds
        dx, dy = snap(MARGIN_M - x0), snap(MARGIN_M - y0)

        def move(geometry):
            return shapely.set_precision(shapely.transform(geometry, lambda c: c + (dx, dy)), 0.001)

        def move_point(p):
            return (round(p[0] + dx, 3), round(p[1] + dy, 3))

        def move_door(d):
            return Door(move_point(d.position), d.width, d.heading, d.depth)

        free = move(self.free)
        place_names = _unique_names(self.requests, self.goals, self.free.bounds)
        regions = []
        region_names = []
        for index, (base, region_kind, box) in enumerate(self.regions):
            place = self.region_place.get(index)
            region_names.append(place_names[place] if place is not None and place_names[place] else base)
        region_names = _dedupe(region_names)
        for index, (_, region_kind, box) in enumerate(self.regions):
            polygon = move(shapely.box(*box))
            if free.intersection(polygon).area > 0.5 * polygon.area:
                regions.append(Region(region_names[index], region_kind, polygon))
        places = tuple(
            Place(place_names[i], r.category, move_point(g), None if r.region is None else region_names[r.region])
            for i, (r, g) in enumerate(zip(self.requests, self.goals, strict=True))
            if g is not None
        )
        obstacles = tuple(Obstacle(o.kind, move(o.polygon), o.height) for o in self.obstacles)
        near_free = free.buffer(0.05)
        doors = tuple(move_door(d) for d in self.doors if near_free.contains(shapely.Point(move_point(d.position))))
        closed = tuple(move_door(d) for d in self.closed_doors
                       if near_free.contains(shapely.Point(move_point(d.position))))
        return FloorPlan(name=name, kind=kind, free_space=MultiPolygon([free]), obstacles=obstacles,
                         regions=tuple(regions), places=places, doors=doors, closed_doors=closed,
                         wall_height=self.wall_height, style=style, metadata=metadata)


def _box_array(boxes: list[Box]) -> np.ndarray:
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return shapely.box(b[:, 0], b[:, 1], b[:, 2], b[:, 3])


def _box_gaps(boxes: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Distances between each row of ``boxes`` (N, 4) and ``box``; a lower bound for the shapes inside."""
    gx = np.maximum(0.0, np.maximum(boxes[:, 0] - box[2], box[0] - boxes[:, 2]))
    gy = np.maximum(0.0, np.maximum(boxes[:, 1] - box[3], box[1] - boxes[:, 3]))
    return np.hypot(gx, gy)


def _unique_names(requests: list[_PlaceRequest], goals: list, bounds: tuple) -> list[str]:
    """Final place names: repeated amenities get a compass word ("Toilets North"), then a number."""
    kept = [r for r, g in zip(requests, goals, strict=True) if g is not None]
    counts = Counter(r.base for r in kept)
    names = []
    for r, g in zip(requests, goals, strict=True):
        if g is None:
            names.append("")
        elif r.repeatable and counts[r.base] > 1:
            names.append(f"{r.base} {compass_name(g, bounds)}")
        else:
            names.append(r.base)
    return _dedupe(names)


def _dedupe(names: list[str]) -> list[str]:
    used: set[str] = set()
    out = []
    for name in names:
        unique, number = name, 2
        while name and unique in used:
            unique, number = f"{name} {number}", number + 1
        used.add(unique)
        out.append(unique)
    return out
