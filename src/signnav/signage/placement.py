"""Where sign faces go and what they show.

Every decision point gets one face per approach branch (and, in open halls, more between them), turned
towards walkers who arrive that way:
on the wall that closes the junction ahead of them when there is one (the far wall of a T seen from its stem,
the wall of a corner), else hanging from the ceiling inside the decision area, on the approach's side. A
face has a row per arrow class; each place of the building is served by the row of the arrow that the
smoothed shortest path from the face's approach to that place takes at the decision point. Each place also
gets an arrival mark at its goal, where a walker arriving there sees it ahead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry import LineString

from signnav.geometry import heading_of, heading_vector, round_heading, wrap_angle
from signnav.navigation.grid import NavGrid
from signnav.navigation.paths import PathPlanner
from signnav.scenes.floorplan import FloorPlan
from signnav.scenes.semantics import DecisionPoint, SignFace, SignRow
from signnav.scenes.textures import sign_face_size
from signnav.signage.arrows import ROW_ORDER, arrow_class, path_turn

# A place this close (m) to where arrows are read from is behind a walker who comes that way.
PASSED_PLACE_M = 1.5
# A hanging face keeps this far (m) from walls, so that it does not hang in a doorway where its jambs hide it.
MIN_HANGING_CLEARANCE_M = 0.45
# A face is put on the wall ahead of walkers only if that wall is at most this far (m) beyond the centre.
MAX_WALL_SIGN_DISTANCE_M = 3.0


@dataclass(frozen=True)
class SignageConfig:
    """How signs are placed.

    Attributes:
        reading_distance: a face is meant to be read from up to this far, metres.
        hanging_center_z: height (m) of a hanging face's centre (kept clear of the ceiling).
        wall_center_z: height (m) of a wall-mounted face's centre.
        hanging_inset: a hanging face hangs this fraction of the decision radius from the centre, or nearer.
        approach_distance: arrows are computed from a start this far (m) beyond the decision area (close, so
            that the path from there does not leave by another junction first).
        head_clearance: the lowest edge of a hanging face is at least this high (m) where the ceiling allows.
        max_face_gap_deg: in open space, faces of a decision point are turned at most this far apart.
        labels: draw place names beside the arrows (the paper's signs carry arrows only).
        corners: put signs at corners too (they have no choice, but tell the walker which way
            the corridor goes).
    """

    reading_distance: float = 10.0
    hanging_center_z: float = 2.3
    wall_center_z: float = 1.9
    hanging_inset: float = 0.6
    approach_distance: float = 0.5
    labels: bool = False
    corners: bool = True
    head_clearance: float = 1.9
    max_face_gap_deg: float = 90.0

    def __post_init__(self) -> None:
        if self.reading_distance <= 0:
            raise ValueError(f"SignageConfig.reading_distance must be positive, got {self.reading_distance}")
        if not 0.0 <= self.hanging_inset <= 1.0:
            raise ValueError(f"SignageConfig.hanging_inset must be in [0, 1], got {self.hanging_inset}")


def place_signs(
    plan: FloorPlan,
    grid: NavGrid,
    planner: PathPlanner,
    decision_points: tuple[DecisionPoint, ...],
    config: SignageConfig | None = None,
) -> tuple[SignFace, ...]:
    """Sign faces for every approach of every decision point, and an arrival mark for every place."""
    config = config or SignageConfig()
    faces: list[SignFace] = []
    for point in decision_points:
        if point.kind == "corner" and not config.corners:
            continue
        for branch, heading in face_headings(grid, point, config):
            rows = _rows_for_approach(plan, grid, planner, point, heading, config)
            if rows:
                faces.append(_mount_face(plan, grid, point, branch, heading, rows, len(faces), config))
    for place in plan.places:
        faces.append(_arrival_face(plan, grid, planner, decision_points, place, len(faces), config, faces))
    return tuple(faces)


def face_headings(grid: NavGrid, point: DecisionPoint, config: SignageConfig) -> list[tuple[int, float]]:
    """(approach index, heading) of each face of a decision point: one per approach branch, and, where
    walkers can come from between two branches more than ``config.max_face_gap_deg`` apart (open floor
    beyond the decision area, as in a hall or an open-plan bay), more faces in between, each filed under the
    nearest branch."""
    out = [(i, float(h)) for i, h in enumerate(point.approaches)]
    if len(point.approaches) < 2:
        return out
    order = sorted(point.approaches)
    centre = np.asarray(point.position)
    for a, b in zip(order, order[1:] + [order[0] + 2.0 * math.pi], strict=True):
        gap = b - a
        extra = int(math.ceil(gap / math.radians(config.max_face_gap_deg) - 1e-6)) - 1
        slot = gap / (extra + 1)
        for k in range(1, extra + 1):
            tries = [
                h
                for h in (a + k * slot + t for t in np.linspace(-0.25 * slot, 0.25 * slot, 5))
                if min(abs(float(wrap_angle(h - x))) for x in point.approaches) >= math.radians(45.0)
            ]
            reach = [
                float(
                    np.linalg.norm(
                        approach_start(grid, point, h, point.radius + config.approach_distance) - centre
                    )
                )
                for h in tries
            ]
            if reach and max(reach) >= point.radius + 0.3:  # open floor there: someone may come from it
                heading = float(wrap_angle(tries[int(np.argmax(reach))]))
                nearest = int(np.argmin([abs(float(wrap_angle(heading - h))) for h in point.approaches]))
                out.append((nearest, heading))
    return out


def approach_start(grid: NavGrid, point: DecisionPoint, heading: float, distance: float) -> np.ndarray:
    """The navigable point on the approach line ``heading`` nearest ``distance`` m from the centre, with no
    wall between it and the centre (furniture may stand between)."""
    centre = np.asarray(point.position)
    direction = heading_vector(heading)
    for d in np.arange(distance, 0.0, -0.1):
        candidate = centre + d * direction
        if grid.is_navigable(candidate) and grid.wall_line_of_sight(centre, candidate).all():
            return candidate
    return centre.copy()


def _rows_for_approach(plan, grid, planner, point, heading, config) -> tuple[SignRow, ...]:
    start = approach_start(grid, point, heading, point.radius + config.approach_distance)
    heading_in = heading + math.pi
    served: dict[str, list[str]] = {}
    for place in plan.places:
        goal = np.asarray(place.position)
        if np.linalg.norm(goal - start) < PASSED_PLACE_M:  # the walker has just come from it
            served.setdefault("back", []).append(place.name)
            continue
        path = planner.reference_path(start, goal)
        if path is None:
            continue
        unreached = math.pi if point.kind == "corner" else None  # a corner has one way on; any other is back
        turn = path_turn(
            path,
            np.asarray(point.position),
            point.radius,
            heading_in,
            grid=grid,
            unreached=unreached,
            branches=point.approaches,
        )
        arrow = arrow_class(turn)
        served.setdefault(arrow, []).append(place.name)
    return tuple(SignRow(arrow, tuple(served[arrow])) for arrow in ROW_ORDER if arrow in served)


def _mount_face(plan, grid, point, branch, heading, rows, index, config) -> SignFace:
    width, height = sign_face_size(len(rows), config.labels)
    centre = np.asarray(point.position)
    heading_in = heading + math.pi
    # Only a wall close beyond the centre (a T, a corner) carries the face; a hall's far
    # wall is too far to read.
    wall = _ray_to_wall(plan, centre, heading_in, min(point.radius + 1.0, MAX_WALL_SIGN_DISTANCE_M))
    if wall is not None:
        xy = wall - 0.03 * heading_vector(heading_in)
        z = min(config.wall_center_z, plan.wall_height - 0.15 - height / 2)
        mount = "wall"
    else:
        xy = _hanging_position(grid, point, heading, config)
        mount = "hanging"
        width = min(width, max(0.3, 2.0 * float(grid.clearance_at(xy)) - 0.1))
        z, width, height = _hanging_height(plan, config, width, height)
    return SignFace(
        index=index,
        decision_point=point.index,
        approach=branch,
        mount=mount,
        center=(round(float(xy[0]), 3), round(float(xy[1]), 3), round(float(z), 3)),
        normal_heading=round_heading(heading),
        width=round(float(width), 3),
        height=round(float(height), 3),
        rows=rows,
    )


def _hanging_height(plan: FloorPlan, config: SignageConfig, width: float, height: float):
    """(centre z, width, height) of a hanging face: its bottom above head height and its top below the
    ceiling, scaled down (rows and all) when the room between is smaller than the face."""
    room = plan.wall_height - 0.1 - config.head_clearance
    if height > room > 0.2:
        width, height = width * room / height, room
    z = max(config.hanging_center_z, config.head_clearance + height / 2)
    return min(z, plan.wall_height - 0.1 - height / 2), width, height


def _hanging_position(
    grid: NavGrid, point: DecisionPoint, heading: float, config: SignageConfig
) -> np.ndarray:
    """Where a hanging face turned to one approach goes: on the approach's side of the centre, as far out as
    ``hanging_inset`` of the decision radius, at the spot that the most of a fan of approach points (the
    approach line and 10 and 20 degrees either side of it) see past pillars and walls."""
    centre = np.asarray(point.position)
    fan = np.array(
        [
            approach_start(
                grid, point, heading + math.radians(delta), point.radius + config.approach_distance
            )
            for delta in (0.0, -10.0, 10.0, -20.0, 20.0)
        ]
    )
    best, best_seen = None, -1
    for d in np.arange(config.hanging_inset * point.radius, 0.2, -0.2):
        candidate = centre + d * heading_vector(heading)
        if not (
            grid.sample(grid.sight, candidate, outside=False)
            and float(grid.clearance_at(candidate)) >= MIN_HANGING_CLEARANCE_M
            and grid.wall_line_of_sight(centre, candidate).all()
        ):
            continue
        seen = int(grid.line_of_sight(fan, np.repeat(candidate[None], len(fan), axis=0)).sum())
        if seen > best_seen:
            best, best_seen = candidate, seen
        if seen == len(fan):
            break
    return best if best is not None else approach_start(grid, point, heading, 0.5 * point.radius)


ARRIVAL_LOWEST_CENTRE_M = 0.9


def _arrival_face(plan, grid, planner, decision_points, place, index, config, faces=()) -> SignFace:
    goal = np.asarray(place.position)
    heading = _arrival_heading(grid, planner, decision_points, goal)
    width, height = sign_face_size(1, config.labels)
    wall = _ray_to_wall(plan, goal, heading, 4.0)
    z = 1.6
    if wall is not None:
        xy = wall - 0.03 * heading_vector(heading)
        # Below any face already on that bit of wall (a direction sign at a corner), or hanging if none fits.
        for other in faces:
            if other.mount == "wall" and math.cos(other.normal_heading - (heading + math.pi)) > 0.9:
                lateral = float(np.linalg.norm(np.asarray(other.center[:2]) - xy))
                if lateral < (other.width + width) / 2.0 + 0.05:
                    z = min(z, other.center[2] - other.height / 2.0 - height / 2.0 - 0.05)
        if z < ARRIVAL_LOWEST_CENTRE_M:
            wall = None
    if wall is not None:
        mount = "wall"
    else:
        xy, mount = goal + 1.5 * heading_vector(heading), "hanging"
        z, width, height = _hanging_height(plan, config, width, height)
    return SignFace(
        index=index,
        decision_point=None,
        approach=None,
        mount=mount,
        center=(round(float(xy[0]), 3), round(float(xy[1]), 3), round(float(z), 3)),
        normal_heading=round_heading(heading + math.pi),
        width=round(float(width), 3),
        height=round(float(height), 3),
        rows=(SignRow("arrival", (place.name,)),),
    )


def _arrival_heading(grid, planner, decision_points, goal) -> float:
    """Heading in which walkers arrive at ``goal``: the end of the path from the nearest decision point."""
    far = [p for p in decision_points if np.linalg.norm(np.asarray(p.position) - goal) > p.radius + 2.0]
    far.sort(key=lambda p: float(np.linalg.norm(np.asarray(p.position) - goal)))
    sources = [np.asarray(p.position) for p in far[:1]]
    sources += [
        planner.graph.nodes[i] for i in np.argsort(-np.linalg.norm(planner.graph.nodes - goal, axis=1))[:1]
    ]
    for source in sources:
        path = planner.reference_path(source, goal)
        if path is not None and len(path) >= 3:
            return heading_of(path[-1] - path[max(0, len(path) - 7)])
    return 0.0


def _ray_to_wall(plan: FloorPlan, origin: np.ndarray, heading: float, max_range: float) -> np.ndarray | None:
    """First point along ``heading`` from ``origin`` on a wall face (the free space's boundary), or None."""
    ray = LineString([origin, origin + max_range * heading_vector(heading)])
    hits = ray.intersection(plan.free_space.boundary)
    if hits.is_empty:
        return None
    points = [np.asarray(g.coords[0]) for g in getattr(hits, "geoms", [hits])]
    return min(points, key=lambda q: float(np.linalg.norm(q - origin)))
