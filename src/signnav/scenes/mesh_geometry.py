"""The geometry a scene's mesh is built of (:mod:`signnav.scenes.mesh`): parts of (vertices, faces, uv),
vertical quads, segments extruded into walls, and polygons triangulated into floors, ceilings and caps.

Faces wind counter-clockwise seen from the side they face; texture coordinates follow trimesh's convention
(v up). World frame of :mod:`signnav.geometry` (z up).
"""

from __future__ import annotations

import numpy as np
import shapely
import trimesh
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from signnav.geometry import face_right_heading, heading_vector

# (vertices (N, 3), faces (M, 3), uv (N, 2)) of one part.
Part = tuple[np.ndarray, np.ndarray, np.ndarray]


def quad_part(corners: np.ndarray, uv: np.ndarray) -> Part:
    """Quads from corners (N, 4, 3) in counter-clockwise order seen from the front, and their uv (N, 4, 2)."""
    n = len(corners)
    base = 4 * np.arange(n)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
    return (
        corners.reshape(-1, 3).astype(np.float64),
        faces.astype(np.int64),
        uv.reshape(-1, 2).astype(np.float64),
    )


def merge_parts(parts: list[Part]) -> Part:
    """One part holding the triangles of all ``parts`` (the empty part for none)."""
    parts = [p for p in parts if len(p[1])]
    if not parts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 2))
    offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    return (
        np.concatenate([p[0] for p in parts]),
        np.concatenate([p[1] + o for p, o in zip(parts, offsets, strict=True)]),
        np.concatenate([p[2] for p in parts]),
    )


def extrude(
    segments: np.ndarray, along_m: np.ndarray, z0: float, z1: float, tile: tuple[float, float]
) -> Part:
    """Vertical quads over segments (N, 4) facing the right of each segment (from x0, y0 to x1, y1).

    ``along_m`` is the distance along the ring at each segment's start, for continuous texture coordinates.
    """
    p0 = np.column_stack([segments[:, :2], np.full(len(segments), z0)])
    p1 = np.column_stack([segments[:, 2:], np.full(len(segments), z0)])
    up = np.array([0.0, 0.0, z1 - z0])
    corners = np.stack([p0, p1, p1 + up, p0 + up], axis=1)
    u0 = along_m / tile[0]
    u1 = (along_m + np.hypot(*(segments[:, 2:] - segments[:, :2]).T)) / tile[0]
    v0, v1 = np.full_like(u0, z0 / tile[1]), np.full_like(u0, z1 / tile[1])
    uv = np.stack([np.column_stack(c) for c in ((u0, v0), (u1, v0), (u1, v1), (u0, v1))], axis=1)
    return quad_part(corners, uv)


def along_ring(segments: np.ndarray) -> np.ndarray:
    """Distance along its ring of each segment's start; a ring restarts where a segment leaves a gap."""
    lengths = np.hypot(*(segments[:, 2:] - segments[:, :2]).T)
    starts = np.ones(len(segments), dtype=bool)
    starts[1:] = np.any(np.abs(segments[1:, :2] - segments[:-1, 2:]) > 1e-9, axis=1)
    cumulative = np.cumsum(lengths) - lengths
    ring_start = np.maximum.accumulate(np.where(starts, np.arange(len(segments)), 0))
    return cumulative - cumulative[ring_start]


def _triangulate(polygon: Polygon) -> tuple[np.ndarray, np.ndarray]:
    """Counter-clockwise triangles (vertices (N, 2), faces (M, 3)) covering ``polygon``."""
    vertices, faces = trimesh.creation.triangulate_polygon(polygon, engine="earcut")
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    faces = np.where((cross < 0)[:, None], faces[:, [0, 2, 1]], faces)
    return np.asarray(vertices, dtype=np.float64), faces[np.abs(cross) > 1e-12]


def polygons_of(geometry: shapely.Geometry) -> list[Polygon]:
    return [
        orient(g, sign=1.0)
        for g in getattr(geometry, "geoms", [geometry])
        if isinstance(g, Polygon) and g.area > 0
    ]


def flat_part(geometry: shapely.Geometry, z: float, up: bool, tile: tuple[float, float]) -> Part:
    """The (multi)polygon triangulated at height ``z``, facing up or down, with world-scaled uv."""
    parts = []
    for polygon in polygons_of(geometry):
        vertices, faces = _triangulate(polygon)
        faces = faces if up else faces[:, [0, 2, 1]]
        parts.append(
            (np.column_stack([vertices, np.full(len(vertices), z)]), faces, vertices / np.asarray(tile))
        )
    return merge_parts(parts)


def vertical_quad(
    center: np.ndarray, normal_heading: float, width: float, z0: float, z1: float
) -> np.ndarray:
    """Corners (4, 3) of a vertical rectangle facing ``normal_heading``: left-bottom, right-bottom, right-top,
    left-top as a reader in front of it sees them (counter-clockwise from the front)."""
    right = np.append(heading_vector(face_right_heading(normal_heading)), 0.0) * (width / 2.0)
    bottom = np.array([center[0], center[1], z0])
    top = np.array([center[0], center[1], z1])
    return np.stack([bottom - right, bottom + right, top + right, top - right])
