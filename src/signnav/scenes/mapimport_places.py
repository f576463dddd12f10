"""The places of an imported map (:mod:`signnav.scenes.mapimport`): named points read from a places file and
settled clear of the walls, or places found automatically (:mod:`signnav.scenes.placefinding`).

Positions are world metres in the map frame of :mod:`signnav.scenes.occupancy`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Point

from signnav.errors import SignnavError
from signnav.scenes import placefinding
from signnav.scenes.occupancy import OccupancyMap, is_number, read_yaml_mapping

# (name, category, (x, y)) of a place's goal.
Goal = tuple[str, str, tuple[float, float]]


def load_places_file(path: str | Path) -> list[tuple[str, float, float]]:
    """Read named points, YAML or JSON: ``{"places": [{"name": "Kitchen", "x": 12.3, "y": 4.5}, ...]}``.

    Raises:
        SignnavError: a missing file, bad syntax, a missing field, a non-numeric coordinate or a repeated
            name.
    """
    path = Path(path)
    doc = read_yaml_mapping(path)  # JSON is YAML
    entries = doc.get("places")
    if not isinstance(entries, list):
        raise SignnavError(f"{path}: expected a list under 'places' of {{name, x, y}} entries")
    places: list[tuple[str, float, float]] = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict) or not {"name", "x", "y"} <= set(entry):
            raise SignnavError(f"{path}: place {i + 1} must have name, x and y, got {entry!r}")
        name = entry["name"]
        if (
            not isinstance(name, str)
            or not name.strip()
            or not is_number(entry["x"])
            or not is_number(entry["y"])
        ):
            raise SignnavError(f"{path}: place {i + 1} needs a text name and numeric x and y, got {entry!r}")
        if any(name == p[0] for p in places):
            raise SignnavError(f"{path}: place {name!r} appears twice")
        places.append((name, float(entry["x"]), float(entry["y"])))
    return places


def given_goals(
    places: list[tuple[str, float, float]],
    occ: OccupancyMap,
    free: np.ndarray,
    clearance: np.ndarray,
    walkable: shapely.Geometry,
    margin_m: float,
    spare_m: float,
) -> list[Goal]:
    """The goals of the given places (name, x, y), category "named": each where it is, or moved to the
    nearest point ``margin_m`` clear of walls when it is closer (see :func:`_settle`).

    Raises:
        SignnavError: a repeated name, a place outside ``walkable``, or one with no clear point near it.
    """
    names = [n for n, _, _ in places]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise SignnavError(f"{_where(occ)}: places must have unique names; repeated: {', '.join(repeated)}")
    return [
        (n, "named", _settle(n, x, y, occ, free, clearance, walkable, margin_m, spare_m))
        for n, x, y in places
    ]


def found_goals(
    occ: OccupancyMap,
    free: np.ndarray,
    clearance: np.ndarray,
    labels: np.ndarray,
    segments: list[placefinding.Segment],
    walkable: shapely.Geometry,
    goal_clearance_m: float,
    spacing_m: float,
) -> list[Goal]:
    """The goals of the places found in the free mask (:func:`signnav.scenes.placefinding.find_places`)
    that lie in ``walkable``."""
    found = placefinding.find_places(
        free, clearance, labels, segments, occ.resolution, goal_clearance_m, spacing_m
    )
    named = [(n, cat, tuple(float(v) for v in occ.pixel_to_world([r], [c])[0])) for n, cat, r, c in found]
    # The polygon is simplified, the mask is not: a goal on the mask's edge of clearance may fall just
    # outside.
    return [(n, cat, xy) for n, cat, xy in named if walkable.contains(Point(xy))]


def _settle(
    name: str,
    x: float,
    y: float,
    occ: OccupancyMap,
    free: np.ndarray,
    clearance: np.ndarray,
    walkable: shapely.Geometry,
    margin_m: float,
    spare_m: float,
) -> tuple[float, float]:
    """A given place's goal: where it is, or the nearest point ``margin_m`` clear when it is too close; the
    mask is searched for ``margin_m + spare_m`` of clearance (the simplified polygon may stand ``spare_m``
    nearer than the pixels)."""
    if not walkable.contains(Point(x, y)):
        raise SignnavError(
            f"{_where(occ)}: place {name!r} at ({x:.2f}, {y:.2f}) is not in the map's free space"
        )
    if walkable.boundary.distance(Point(x, y)) >= margin_m:
        return (x, y)
    rc = occ.world_to_pixel(x, y)
    moved = placefinding.nearest_clear_pixel(free, clearance, rc, margin_m + spare_m, occ.resolution)
    if moved is None:
        raise SignnavError(
            f"{_where(occ)}: place {name!r} at ({x:.2f}, {y:.2f}) is within {margin_m} m of a wall "
            "and no point near it has that clearance"
        )
    wx, wy = occ.pixel_to_world([moved[0]], [moved[1]])[0]
    return (float(wx), float(wy))


def _where(occ: OccupancyMap) -> str:
    return Path(occ.source).name if occ.source else "map"
