"""The floor plan: the 2-D world model that procedural buildings and imported maps both end as.

A floor plan is one storey. Its ``free_space`` is the floor a person can stand on before furniture is put in:
the inner faces of the walls are its boundary (exterior and interior rings alike), and door openings are
narrow passages of it. ``obstacles`` stand on that floor (pillars, benches, counters, planters) with their own
heights. Everything is in metres, in the world frame of :mod:`signnav.geometry`.

Walls are vertical from the floor (z = 0) to ``wall_height``; the ceiling is flat at ``wall_height``. That
makes every floor plan a 2.5-D scene.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, mapping, shape

BuildingKind = Literal["hospital", "airport", "office", "imported"]
BUILDING_KINDS: tuple[str, ...] = ("hospital", "airport", "office", "imported")
OBSTACLE_KINDS: tuple[str, ...] = ("pillar", "bench", "counter", "planter", "clutter")
REGION_KINDS: tuple[str, ...] = (
    "corridor",
    "hall",
    "room",
    "ward",
    "concourse",
    "pier",
    "gate",
    "core",
    "open_plan",
    "meeting",
    "lobby",
    "other",
)


@dataclass(frozen=True)
class Obstacle:
    """Something standing on the floor that a robot must pass around.

    Attributes:
        kind: one of ``OBSTACLE_KINDS``.
        polygon: footprint, a shapely Polygon in metres.
        height: top of the obstacle above the floor, metres (a pillar reaches the ceiling).
    """

    kind: str
    polygon: Polygon
    height: float


@dataclass(frozen=True)
class Region:
    """A named part of the building: a corridor, a hall, a room, a gate area.

    Attributes:
        name: human name ("Corridor B", "Main hall", "Room 214").
        kind: one of ``REGION_KINDS``.
        polygon: the region's floor, a shapely Polygon (a subset of the free space, before obstacles).
    """

    name: str
    kind: str
    polygon: Polygon


@dataclass(frozen=True)
class Place:
    """A destination with a goal point, named as the building's kind names it ("Gate 12", "Radiology").

    Attributes:
        name: unique within the floor plan.
        category: what sort of place ("gate", "department", "room", "lifts", "stairs", "toilets", "exit",
            "reception", "cafe", "meeting", "office", "ward", "dead_end", "hall", "named").
        position: goal point (x, y) in metres, in free space away from walls and obstacles.
        region: name of the region that holds it, or None.
    """

    name: str
    category: str
    position: tuple[float, float]
    region: str | None = None


@dataclass(frozen=True)
class Door:
    """A door opening in a wall: a passage of the free space.

    Attributes:
        position: centre of the opening (x, y).
        width: clear width of the opening, metres.
        heading: direction across the opening (the way a walker goes through), radians.
        depth: wall thickness at the opening, metres.
    """

    position: tuple[float, float]
    width: float
    heading: float
    depth: float = 0.2


@dataclass(frozen=True)
class Style:
    """The look of a building, so that RGB carries information and buildings differ.

    Colours are RGB in [0, 1]. ``floor_pattern`` is "tiles", "carpet", "terrazzo" or "wood".
    """

    wall_color: tuple[float, float, float] = (0.85, 0.85, 0.82)
    accent_color: tuple[float, float, float] = (0.3, 0.5, 0.7)
    floor_color: tuple[float, float, float] = (0.7, 0.7, 0.68)
    floor_pattern: str = "tiles"
    ceiling_color: tuple[float, float, float] = (0.95, 0.95, 0.95)
    door_color: tuple[float, float, float] = (0.55, 0.4, 0.25)
    obstacle_color: tuple[float, float, float] = (0.5, 0.5, 0.5)


@dataclass(frozen=True)
class FloorPlan:
    """One storey of a building, in metres.

    Attributes:
        name: the scene id ("hospital-003").
        kind: one of ``BUILDING_KINDS``.
        free_space: the floor before furniture; its boundary is the walls' inner faces.
        obstacles: things on the floor, each with a footprint and a height.
        regions: named parts (corridors, halls, rooms).
        places: named destinations with goal points.
        doors: door openings (passages of ``free_space``) and closed doors (``closed_doors``, drawn on walls).
        closed_doors: doors drawn on a wall that cannot be passed (their centre lies on the wall line).
        wall_height: height of walls and the flat ceiling, metres.
        style: colours and floor pattern.
        metadata: free-form facts about how it was made (seed, target area, source map), JSON-serialisable.
    """

    name: str
    kind: str
    free_space: MultiPolygon
    obstacles: tuple[Obstacle, ...] = ()
    regions: tuple[Region, ...] = ()
    places: tuple[Place, ...] = ()
    doors: tuple[Door, ...] = ()
    closed_doors: tuple[Door, ...] = ()
    wall_height: float = 3.0
    style: Style = field(default_factory=Style)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in BUILDING_KINDS:
            raise ValueError(f"FloorPlan.kind must be one of {BUILDING_KINDS}, got {self.kind!r}")
        if isinstance(self.free_space, Polygon):
            object.__setattr__(self, "free_space", MultiPolygon([self.free_space]))
        if self.free_space.is_empty:
            raise ValueError("FloorPlan.free_space is empty: the plan has no floor")
        if self.wall_height <= 0:
            raise ValueError(f"FloorPlan.wall_height must be positive, got {self.wall_height}")
        names = [p.name for p in self.places]
        if len(set(names)) != len(names):
            raise ValueError("FloorPlan.places must have unique names")

    @property
    def floor_area_m2(self) -> float:
        """Area of the free floor, obstacle footprints removed."""
        return float(self.walkable().area)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the free space."""
        return tuple(float(v) for v in self.free_space.bounds)  # type: ignore[return-value]

    def walkable(self) -> shapely.Geometry:
        """Free space with obstacle footprints removed."""
        if not self.obstacles:
            return self.free_space
        return self.free_space.difference(shapely.union_all([o.polygon for o in self.obstacles]))

    def place(self, name: str) -> Place:
        """The place called ``name``; KeyError naming the known places otherwise."""
        for p in self.places:
            if p.name == name:
                return p
        raise KeyError(f"no place {name!r} in {self.name}; places: {', '.join(p.name for p in self.places)}")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict (coordinates rounded to the millimetre)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "free_space": _geom_to_json(self.free_space),
            "obstacles": [
                {"kind": o.kind, "height": round(o.height, 3), "polygon": _geom_to_json(o.polygon)}
                for o in self.obstacles
            ],
            "regions": [
                {"name": r.name, "kind": r.kind, "polygon": _geom_to_json(r.polygon)} for r in self.regions
            ],
            "places": [
                {"name": p.name, "category": p.category, "position": _round(p.position), "region": p.region}
                for p in self.places
            ],
            "doors": [_door_to_json(d) for d in self.doors],
            "closed_doors": [_door_to_json(d) for d in self.closed_doors],
            "wall_height": self.wall_height,
            "style": {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.style.__dict__.items()},
            "metadata": self.metadata,
        }

    def as_saved(self) -> FloorPlan:
        """This plan as it reads back from its saved form (coordinates rounded to the millimetre): build on
        this, so that what is computed from a plan is what a later load of it computes again."""
        import json

        return FloorPlan.from_dict(json.loads(json.dumps(self.to_dict())))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FloorPlan:
        """Inverse of :meth:`to_dict`; raises KeyError/ValueError on malformed input."""
        style = data.get("style", {})
        return cls(
            name=data["name"],
            kind=data["kind"],
            free_space=shape(data["free_space"]),
            obstacles=tuple(
                Obstacle(o["kind"], shape(o["polygon"]), float(o["height"]))
                for o in data.get("obstacles", [])
            ),
            regions=tuple(Region(r["name"], r["kind"], shape(r["polygon"])) for r in data.get("regions", [])),
            places=tuple(
                Place(p["name"], p["category"], tuple(p["position"]), p.get("region"))
                for p in data.get("places", [])
            ),
            doors=tuple(_door_from_json(d) for d in data.get("doors", [])),
            closed_doors=tuple(_door_from_json(d) for d in data.get("closed_doors", [])),
            wall_height=float(data.get("wall_height", 3.0)),
            style=Style(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in style.items()}),
            metadata=dict(data.get("metadata", {})),
        )


def wall_segments(plan: FloorPlan) -> np.ndarray:
    """Wall faces as segments, shape (N, 4): x0, y0, x1, y1, with free space on the left of each segment.

    Exterior rings run counter-clockwise and holes clockwise (shapely's orient), so walking from (x0, y0) to
    (x1, y1) the floor is on the left and the wall's inward normal is the segment direction turned +90 deg.
    """
    segments = []
    for poly in plan.free_space.geoms:
        poly = shapely.geometry.polygon.orient(poly, sign=1.0)
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)
            segments.append(np.column_stack([xy[:-1], xy[1:]]))
    return np.concatenate(segments) if segments else np.zeros((0, 4))


def rasterize(
    geometry: shapely.Geometry, origin: tuple[float, float], shape_rc: tuple[int, int], resolution: float
) -> np.ndarray:
    """Rasterise a (multi)polygon onto a grid: True where a cell's centre is inside.

    Args:
        geometry: polygon or multipolygon in metres.
        origin: world (x, y) of the grid's lower-left corner (cell (0, 0) spans
            origin .. origin + resolution).
        shape_rc: (rows, cols); row r covers y in [origin_y + r*res, origin_y + (r+1)*res) (row 0 is south).
        resolution: cell size in metres.

    Returns:
        bool array of shape ``shape_rc``.
    """
    from skimage.draw import polygon as fill_polygon

    mask = np.zeros(shape_rc, dtype=bool)
    polys = [geometry] if isinstance(geometry, Polygon) else list(getattr(geometry, "geoms", []))

    def cells_inside(coords: Any) -> tuple[np.ndarray, np.ndarray]:
        xy = np.asarray(coords)
        # Continuous cell coordinates in which cell (r, c) has its centre at the integers (r, c).
        c = (xy[:, 0] - origin[0]) / resolution - 0.5
        r = (xy[:, 1] - origin[1]) / resolution - 0.5
        return fill_polygon(r, c, shape=shape_rc)

    # Larger polygons first, so that an island standing inside another polygon's hole is drawn after the hole.
    for poly in sorted(polys, key=lambda p: -p.area):
        if not isinstance(poly, Polygon) or poly.is_empty:
            continue
        mask[cells_inside(poly.exterior.coords)] = True
        for hole in poly.interiors:
            mask[cells_inside(hole.coords)] = False
    return mask


def largest_component(mask: np.ndarray) -> np.ndarray:
    """The largest 4-connected part of a boolean raster (an empty one stays empty)."""
    from scipy import ndimage

    labels, count = ndimage.label(mask)
    if count <= 1:
        return mask.copy()
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def _round(values: Any, ndigits: int = 3) -> list[float]:
    return [round(float(v), ndigits) for v in values]


def _geom_to_json(geometry: shapely.Geometry) -> dict[str, Any]:
    if not geometry.is_empty:
        # normalize() fixes ring start points and order, so that a saved and reloaded plan saves to the same
        # bytes.
        geometry = shapely.normalize(shapely.set_precision(geometry, 0.001))
    return mapping(geometry)  # type: ignore[return-value]


def _door_to_json(door: Door) -> dict[str, Any]:
    return {
        "position": _round(door.position),
        "width": round(door.width, 3),
        "heading": round(door.heading, 4),
        "depth": round(door.depth, 3),
    }


def _door_from_json(data: dict[str, Any]) -> Door:
    return Door(
        tuple(data["position"]), float(data["width"]), float(data["heading"]), float(data.get("depth", 0.2))
    )
