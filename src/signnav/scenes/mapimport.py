"""Import a robot owner's map, a ROS ``map_server`` occupancy map (YAML + PGM/PNG), as a :class:`FloorPlan`.

The map is read as ``map_server`` reads it (:func:`signnav.scenes.occupancy.load_occupancy_map`). Then
:func:`occupancy_to_floor_plan` cleans it the way a laser map needs and polygonises what is left:

1. free pixels are those with occupancy 0; unknown (-1) and occupied (100) count as not free; the map is cut
   down to the box around them, ``CROP_MARGIN_M`` wider on each side, so that the cost follows the free area,
   not the image's (a large image of unknown grey round a small building), and a box larger than
   ``max_map_area_m2`` is refused before anything big is computed;
2. enclosed specks (occupied or unknown blobs smaller than ``min_obstacle_area_m2`` with free space all round)
   become free: they are sensor noise, not furniture;
3. the free mask is opened by a disk about ``min_passage_m`` across, which removes laser streaks into the
   unknown and any free feature narrower than that, and keeps doors (0.7 m and wider);
4. only the largest 4-connected free part is kept (the main connected free space);
5. the mask is traced by marching squares along the pixel edges, in world coordinates, and simplified by
   ``simplify_m``. Enclosed non-free blobs up to ``max_clutter_area_m2`` (furniture, pillars, a laser's view
   of chair legs) become :class:`Obstacle` s of kind "clutter", ``clutter_height`` tall; larger ones
   (courtyards, unmapped blocks) stay holes of the free space, that is walls up to the ceiling.

Places come from a places file or are found automatically (:mod:`signnav.scenes.mapimport_places`), and the
room segmentation (:mod:`signnav.scenes.placefinding`) fills ``regions``.
The map frame (row 0 north, ``origin`` at the lower-left corner) is that of :mod:`signnav.scenes.occupancy`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import MultiPolygon, Point, Polygon
from skimage import measure

from signnav.errors import SignnavError
from signnav.scenes import placefinding
from signnav.scenes.floorplan import FloorPlan, Obstacle, Place, Region, Style, largest_component
from signnav.scenes.mapimport_places import Goal, found_goals, given_goals, load_places_file
from signnav.scenes.occupancy import DEFAULT_MAX_MAP_PIXELS, FREE, OccupancyMap, load_occupancy_map

__all__ = [
    "MapImportConfig",
    "OccupancyMap",
    "clean_free_mask",
    "import_map",
    "load_occupancy_map",
    "load_places_file",
    "mask_to_polygon",
    "occupancy_to_floor_plan",
]

# Unknown kept round the free space when a map is cut down to it. The hall centres of placefinding come from
# skimage's peak_local_max, which leaves out maxima nearer the array's edge than its min_distance (the place
# spacing, 3 m and up): with 10 m kept, a centre (2 m or more inside the free space) is found as in the whole
# image unless the spacing grows past 12 m.
CROP_MARGIN_M = 10.0


@dataclass(frozen=True)
class MapImportConfig:
    """How an occupancy map becomes a floor plan.

    Attributes:
        agent_radius: radius of the robot, metres; ``min_passage_m`` must be at least its diameter and
            ``goal_clearance_m`` at least the radius.
        min_passage_m: free features narrower than about this are dropped (laser streaks, slivers).
        min_obstacle_area_m2: enclosed occupied or unknown specks smaller than this become free.
        max_clutter_area_m2: enclosed blobs up to this area become clutter obstacles; larger ones stay walls.
        clutter_height: height of clutter obstacles, metres.
        wall_height: height of walls and ceiling, metres.
        simplify_m: tolerance of the polygon simplification, metres (0 keeps every traced vertex).
        goal_clearance_m: least distance from an automatic place's goal to a wall or obstacle.
        place_spacing_m: least distance between two automatic places.
        wall_margin_m: a given place closer than this to a wall is moved to the nearest point this clear.
        name: the floor plan's name; default the YAML file's stem.
        max_map_pixels: the largest map image, in pixels; a larger one is refused before it is decoded.
        max_map_area_m2: the largest box round the map's free pixels, m2. The scene's grids cover it at 5 cm:
            building one takes about 50 KB and 10 ms of a CPU core per m2, so the default (500 m x 500 m)
            asks about 13 GB.
    """

    agent_radius: float = 0.2
    min_passage_m: float = 0.6
    min_obstacle_area_m2: float = 0.05
    max_clutter_area_m2: float = 2.0
    clutter_height: float = 1.0
    wall_height: float = 3.0
    simplify_m: float = 0.05
    goal_clearance_m: float = 0.6
    place_spacing_m: float = 3.0
    wall_margin_m: float = 0.5
    name: str = ""
    max_map_pixels: int = DEFAULT_MAX_MAP_PIXELS
    max_map_area_m2: float = 250_000.0

    def __post_init__(self) -> None:
        positive = (
            "agent_radius",
            "min_passage_m",
            "clutter_height",
            "wall_height",
            "goal_clearance_m",
            "max_map_area_m2",
        )
        non_negative = (
            "min_obstacle_area_m2",
            "max_clutter_area_m2",
            "simplify_m",
            "place_spacing_m",
            "wall_margin_m",
        )
        for name in positive + non_negative:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"MapImportConfig.{name} must be a finite number, got {value!r}")
            if name in positive and value <= 0:
                raise ValueError(f"MapImportConfig.{name} must be positive, got {value}")
            if value < 0:
                raise ValueError(f"MapImportConfig.{name} must be >= 0, got {value}")
        if self.min_passage_m < 2 * self.agent_radius:
            raise ValueError(
                f"MapImportConfig.min_passage_m ({self.min_passage_m}) must be at least the robot's diameter "
                f"2 * agent_radius ({2 * self.agent_radius})"
            )
        if self.goal_clearance_m < self.agent_radius:
            raise ValueError("MapImportConfig.goal_clearance_m must be at least agent_radius")
        if self.max_clutter_area_m2 < self.min_obstacle_area_m2:
            raise ValueError("MapImportConfig.max_clutter_area_m2 must be at least min_obstacle_area_m2")
        if not isinstance(self.max_map_pixels, int) or isinstance(self.max_map_pixels, bool):
            raise ValueError(
                f"MapImportConfig.max_map_pixels must be a whole number, got {self.max_map_pixels!r}"
            )
        if self.max_map_pixels < 1:
            raise ValueError(f"MapImportConfig.max_map_pixels must be at least 1, got {self.max_map_pixels}")


def occupancy_to_floor_plan(
    occ: OccupancyMap, config: MapImportConfig, places: list[tuple[str, float, float]] | None = None
) -> FloorPlan:
    """Clean an occupancy map and turn it into a floor plan (see the module docstring for the steps).

    Args:
        occ: the map.
        config: cleaning and place-finding settings.
        places: named goal points (name, x, y) in world metres; None finds places automatically.

    Raises:
        SignnavError: no free space (before or after cleaning), free space over more than
            ``config.max_map_area_m2``, or a given place outside the free space.

    Warns:
        UserWarning: when the free space runs along the image border (unknown grey read as free, likely).
    """
    name = config.name or (Path(occ.source).stem if occ.source else "imported-map")
    where = occ.source or name
    free_before = occ.occupancy == FREE
    if not free_before.any():
        raise SignnavError(f"{where}: the map has no free pixels (check negate and the thresholds)")
    occ = _around_free(occ, free_before, config.max_map_area_m2, where)
    free_before = occ.occupancy == FREE
    free = clean_free_mask(free_before, occ.resolution, config)
    if not free.any():
        raise SignnavError(
            f"{where}: no free space is left after cleaning: every free area is narrower than "
            f"min_passage_m={config.min_passage_m} m"
        )
    _warn_if_free_reaches_border(free, occ, where)
    free_space, clutter = _free_space_and_clutter(free, occ, config)
    walkable = (
        free_space.difference(shapely.union_all([o.polygon for o in clutter])) if clutter else free_space
    )

    clearance = placefinding.clearance_field(free, occ.resolution)
    labels, segments = placefinding.segment_free_space(free, clearance, occ.resolution)
    named = _goals(occ, config, free, clearance, labels, segments, walkable, places)
    regions, region_names = _regions(labels, segments, named, occ, free_space)
    plan_places = tuple(
        Place(n, cat, (float(xy[0]), float(xy[1])), region_names.get(_label_at(labels, occ, xy)))
        for n, cat, xy in named
    )
    return FloorPlan(
        name=name,
        kind="imported",
        free_space=free_space,
        obstacles=tuple(clutter),
        regions=tuple(regions),
        places=plan_places,
        wall_height=config.wall_height,
        style=Style(),
        metadata=_metadata(occ, free_before, free, places is None),
    )


def _metadata(occ: OccupancyMap, free_before: np.ndarray, free: np.ndarray, automatic: bool) -> dict:
    """What the plan records of its map: source, frame, and the free space before and after cleaning."""
    pixel_m2 = occ.resolution**2
    return {
        "source": Path(occ.source).name if occ.source else "",
        "resolution": occ.resolution,
        "origin": list(occ.origin),
        "image_shape": list(occ.image_shape),
        "free_pixels_before": int(free_before.sum()),
        "free_pixels_after": int(free.sum()),
        "free_area_m2_before": round(float(free_before.sum()) * pixel_m2, 2),
        "free_area_m2_after": round(float(free.sum()) * pixel_m2, 2),
        "places_from": "automatic" if automatic else "given",
    }


def _goals(
    occ: OccupancyMap,
    config: MapImportConfig,
    free: np.ndarray,
    clearance: np.ndarray,
    labels: np.ndarray,
    segments: list[placefinding.Segment],
    walkable: shapely.Geometry,
    places: list[tuple[str, float, float]] | None,
) -> list[Goal]:
    """Every place: the given ones settled clear of walls, or those found."""
    if places is not None:
        return given_goals(places, occ, free, clearance, walkable, config.wall_margin_m, config.simplify_m)
    return found_goals(
        occ, free, clearance, labels, segments, walkable, config.goal_clearance_m, config.place_spacing_m
    )


def import_map(
    yaml_path: str | Path,
    config: MapImportConfig,
    places_path: str | Path | None = None,
    free_thresh: float | None = None,
    occupied_thresh: float | None = None,
) -> FloorPlan:
    """Load a ``map_server`` map (and optionally a places file) and make a floor plan: the CLI's one call.

    ``free_thresh`` / ``occupied_thresh`` override the YAML's thresholds when given.
    """
    places = load_places_file(places_path) if places_path is not None else None
    # Not bound to a name here, so that the whole image is freed once it is cut down to the free space.
    return occupancy_to_floor_plan(
        load_occupancy_map(yaml_path, free_thresh, occupied_thresh, config.max_map_pixels), config, places
    )


def _around_free(occ: OccupancyMap, free: np.ndarray, max_area_m2: float, where: str) -> OccupancyMap:
    """The window of ``occ`` round its free pixels, ``CROP_MARGIN_M`` wider on each side within the image.

    Raises:
        SignnavError: the box round the free pixels is larger than ``max_area_m2``.
    """
    rows = np.flatnonzero(free.any(axis=1))
    cols = np.flatnonzero(free[rows[0] : rows[-1] + 1].any(axis=0))
    height_m = (rows[-1] + 1 - rows[0]) * occ.resolution
    width_m = (cols[-1] + 1 - cols[0]) * occ.resolution
    if width_m * height_m > max_area_m2:
        raise SignnavError(
            f"{where}: the map's free space spans {width_m:.0f} x {height_m:.0f} m "
            f"({width_m * height_m:,.0f} m2), more than the {max_area_m2:,.0f} m2 allowed; "
            f"check its resolution ({occ.resolution:g} m per pixel) "
            "or raise the bound with --max-map-area-m2"
        )
    margin = math.ceil(CROP_MARGIN_M / occ.resolution)
    height, width = occ.occupancy.shape
    return occ.window(
        slice(max(0, rows[0] - margin), min(height, rows[-1] + 1 + margin)),
        slice(max(0, cols[0] - margin), min(width, cols[-1] + 1 + margin)),
    )


def clean_free_mask(free: np.ndarray, resolution: float, config: MapImportConfig) -> np.ndarray:
    """Steps 2-4 of the module docstring on a (H, W) bool free mask; returns a new mask."""
    speck_px = config.min_obstacle_area_m2 / resolution**2
    free = _fill_enclosed_specks(free, speck_px)
    # A disk that fits where clearance (distance to the nearest non-free pixel centre) >= r: r = 3 px at 0.1 m
    # keeps passages of 5 px and more, drops 1-4 px streaks, and a 0.7 m door (7 px) keeps 1 px to spare.
    radius_px = max(1, math.ceil(round(config.min_passage_m / (2.0 * resolution), 6)))
    free = _open_by_disk(free, radius_px)
    free = largest_component(free)
    return _fill_enclosed_specks(free, speck_px)


def _fill_enclosed_specks(free: np.ndarray, max_px: float) -> np.ndarray:
    # Non-free blobs are 8-connected, the complement of a 4-connected free space.
    blobs, count = ndimage.label(~free, structure=np.ones((3, 3), dtype=bool))
    if count == 0:
        return free.copy()
    sizes = np.bincount(blobs.ravel(), minlength=count + 1)
    small = sizes < max_px
    border = np.unique(np.concatenate([blobs[0], blobs[-1], blobs[:, 0], blobs[:, -1]]))
    small[border] = False
    small[0] = False
    return free | small[blobs]


def _open_by_disk(free: np.ndarray, radius_px: int) -> np.ndarray:
    clearance_px = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1]
    seeds = clearance_px >= radius_px
    if not seeds.any():
        return np.zeros_like(free)
    return (ndimage.distance_transform_edt(~seeds) < radius_px) & free


def mask_to_polygon(mask: np.ndarray, occ: OccupancyMap, simplify_m: float = 0.0) -> Polygon:
    """Trace the largest 4-connected part of a (H, W) bool mask into a world Polygon with holes, along pixel
    edges with corners cut by half a pixel, simplified by ``simplify_m``."""
    padded = np.pad(mask, 1).astype(np.float64)
    contours = measure.find_contours(padded, 0.5, fully_connected="low")
    rings = [occ.pixel_to_world(c[:, 0] - 1.0, c[:, 1] - 1.0) for c in contours if len(c) >= 4]
    if not rings:
        return Polygon()
    outer_ring = max(rings, key=lambda r: Polygon(r).area)
    outer = Polygon(outer_ring)
    # Rings outside the largest one belong to other parts of the mask: they are left out.
    holes = [r for r in rings if r is not outer_ring and outer.contains(Point(r[0]))]
    polygon = Polygon(outer.exterior, holes)
    if simplify_m > 0:
        polygon = polygon.simplify(simplify_m, preserve_topology=True)
    if not polygon.is_valid:
        polygon = shapely.make_valid(polygon)
    return _largest_polygon(polygon)


def _free_space_and_clutter(
    free: np.ndarray, occ: OccupancyMap, config: MapImportConfig
) -> tuple[MultiPolygon, list[Obstacle]]:
    polygon = mask_to_polygon(free, occ, config.simplify_m)
    walls, clutter = [], []
    for ring in polygon.interiors:
        footprint = Polygon(ring)
        if footprint.area <= config.max_clutter_area_m2:
            clutter.append(Obstacle("clutter", footprint, config.clutter_height))
        else:
            walls.append(ring)
    return MultiPolygon([Polygon(polygon.exterior, walls)]), clutter


def _largest_polygon(geometry: shapely.Geometry) -> Polygon:
    parts = [g for g in shapely.get_parts(geometry) if isinstance(g, Polygon) and not g.is_empty]
    return max(parts, key=lambda p: p.area) if parts else Polygon()


def _regions(
    labels: np.ndarray,
    segments: list[placefinding.Segment],
    named: list[Goal],
    occ: OccupancyMap,
    free_space: MultiPolygon,
) -> tuple[list[Region], dict[int, str]]:
    """Region polygons, named after the place of their kind they hold ("Room 3"), the others numbered on."""
    # The first place of a region names it: iterate backwards so that the first one written wins.
    holder = {_label_at(labels, occ, xy): n for n, cat, xy in reversed(named) if cat in ("room", "hall")}
    used: dict[str, int] = {}  # the highest number of each kind that a place's name already takes
    for n, cat, _ in named:
        if cat in ("room", "hall"):
            kind, _, number = n.rpartition(" ")
            used[kind] = max(used.get(kind, 0), int(number))
    boxes = ndimage.find_objects(labels)
    regions, names = [], {}
    for seg in sorted(segments, key=lambda s: s.peak_rc):
        title = seg.kind.capitalize()
        name = holder.get(seg.label)
        if name is None or not name.startswith(title):
            used[title] = used.get(title, 0) + 1
            name = f"{title} {used[title]}"
        box = boxes[seg.label - 1]
        polygon = _region_polygon(labels[box] == seg.label, box, occ).intersection(free_space)
        polygon = _largest_polygon(polygon)
        if polygon.is_empty:
            continue
        regions.append(Region(name, seg.kind, polygon))
        names[seg.label] = name
    return regions, names


def _region_polygon(mask: np.ndarray, box: tuple[slice, slice], occ: OccupancyMap) -> Polygon:
    """Trace a crop of the label image: a map whose lower-left corner is the crop's, in the same frame."""
    # The crop's corner in whole-image pixels, so that a window of a map traces what the whole map does.
    r0, c0 = box[0].start + occ.offset[0], box[1].start + occ.offset[1]
    ox, oy, yaw = occ.origin
    dx, dy = c0 * occ.resolution, (occ.image_shape[0] - r0 - mask.shape[0]) * occ.resolution
    cos, sin = math.cos(yaw), math.sin(yaw)
    crop_origin = (ox + cos * dx - sin * dy, oy + sin * dx + cos * dy, yaw)
    crop = OccupancyMap(np.zeros(mask.shape, np.int8), occ.resolution, crop_origin)
    return mask_to_polygon(mask, crop, 0.5 * occ.resolution)


def _label_at(labels: np.ndarray, occ: OccupancyMap, xy: tuple[float, float]) -> int:
    r, c = occ.world_to_pixel(*xy)
    r, c = int(round(r)), int(round(c))
    if 0 <= r < labels.shape[0] and 0 <= c < labels.shape[1]:
        return int(labels[r, c])
    return 0


def _warn_if_free_reaches_border(free: np.ndarray, occ: OccupancyMap, where: str) -> None:
    # A SLAM map has unknown all round; free space along the image edge usually means the unknown grey was
    # read as free (a grey of 206 is free under free_thresh 0.196, for example). ``free`` covers ``occ``, a
    # window: its sides count where they are the image's (the image's top row, bottom row, left and right
    # columns).
    (top, left), (height, width) = occ.offset, occ.image_shape
    sides = (
        (top == 0, free[0]),
        (top + free.shape[0] == height, free[-1]),
        (left == 0, free[:, 0]),
        (left + free.shape[1] == width, free[:, -1]),
    )
    share = sum(int(side.sum()) for on_edge, side in sides if on_edge) / (2 * (height + width))
    if share > 0.1:
        warnings.warn(
            f"{where}: the free space runs along {share:.0%} of the image border; if unknown grey was read "
            "as free, lower free_thresh",
            stacklevel=3,
        )
