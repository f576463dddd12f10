"""The 3-D scene: a textured triangle mesh built from a Scene's floor plan and sign faces.

:func:`build_scene_mesh` returns a ``trimesh.Scene`` in the world frame of :mod:`signnav.geometry` (z up), with
one geometry per material kind, each named after its part (``MESH_PARTS``):

- ``walls``: a vertical quad per wall segment, from the floor to ``wall_height``, facing the free space;
- ``door_frames``: the wall segments inside an open door's opening (its jambs), in the door-frame material;
- ``floor`` and ``ceiling``: the free space triangulated at z = 0 (facing up) and at ``wall_height`` (down);
- ``obstacles``: footprints extruded to their heights (sides and a top cap);
- ``doors``: a door-leaf quad 1 cm in front of the wall for each closed door, on each side with free space;
- ``signs``: a quad per sign face, textured from one atlas of :func:`~signnav.scenes.textures.sign_face_image`;
- ``sign_backs``: a plain panel 1 cm behind each hanging face that has no face back to back with it.

Faces wind counter-clockwise seen from the side they face. Texture coordinates follow trimesh's convention
(v up, the image's bottom row at v = 0). Walls, floors, ceilings and obstacles have world-scaled coordinates
(metres over the material's tile size, ``MATERIAL_TILE_M``), so their textures tile; a sign's texture runs left
to right along ``normal_heading + pi / 2`` and top to bottom along -z, so it reads correctly from the front.
The same Scene always gives the same mesh.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np
import shapely
import trimesh
from PIL import Image
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from signnav.geometry import face_right_heading, heading_of, heading_vector
from signnav.scenes.floorplan import Door, FloorPlan, wall_segments
from signnav.scenes.semantics import Scene, SignFace
from signnav.scenes.textures import SIGN_COLOR_RGB, material_texture, material_tile_m, sign_face_image

MESH_PARTS: tuple[str, ...] = (
    "walls",
    "door_frames",
    "floor",
    "ceiling",
    "obstacles",
    "doors",
    "signs",
    "sign_backs",
)
SIGN_ATLAS_PX_PER_M = 128.0
DOOR_LEAF_HEIGHT_M = 2.1
DOOR_LEAF_WIDTH_M = 0.95
DOOR_LEAF_OFFSET_M = 0.01
SIGN_BACK_OFFSET_M = 0.01
_ATLAS_PAD_PX = 2

# (vertices (N, 3), faces (M, 3), uv (N, 2)) of one part.
Part = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class MeshPart:
    """One material part of a scene's mesh: triangles, texture coordinates and the texture they index.

    Attributes:
        name: the part, one of ``MESH_PARTS``.
        material: the material's name in the GLB.
        vertices: (N, 3) float64, world frame.
        faces: (M, 3) int64, counter-clockwise seen from the front.
        uv: (N, 2) float64, trimesh's convention (v up).
        image: (H, W, 3) uint8 texture.
        quads: the part's vertical quads as (vertices, faces, uv) of whole quads (four corners each, left-bottom,
            right-bottom, right-top, left-top seen from the front), for renderers that use the 2.5-D structure;
            the part's other triangles (obstacle caps) are the rest of ``faces``.
        caps: for "obstacles", (vertices, faces, uv) of the horizontal caps.
        groups: for "obstacles", the obstacle (polygon) each quad of ``quads`` belongs to.
    """

    name: str
    material: str
    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    image: np.ndarray
    quads: Part
    caps: Part | None = None
    groups: np.ndarray | None = None


def scene_parts(
    scene: Scene, labels: bool = False, sign_px_per_m: float = SIGN_ATLAS_PX_PER_M
) -> list[MeshPart]:
    """The parts of ``scene``'s mesh in ``MESH_PARTS`` order, empty parts left out.

    Args:
        scene: floor plan and sign faces.
        labels: draw place names beside the arrows on the signs.
        sign_px_per_m: resolution of the sign atlas (the GLB uses ``SIGN_ATLAS_PX_PER_M``; a renderer may ask
            for more, so that arrows stay sharp in a close-up).
    """
    plan = scene.plan
    seed = zlib.crc32(plan.name.encode())
    walls, frames = _walls(plan)
    signs, atlas = _signs(scene.sign_faces, labels, sign_px_per_m)
    sides, caps, groups = _obstacles(plan)
    empty = _merge([])
    built = {
        "walls": (walls, None, "wall"),
        "door_frames": (frames, None, "door_frame"),
        "floor": (empty, _flat(plan.free_space, 0.0, True, material_tile_m("floor", plan.style)), "floor"),
        "ceiling": (
            empty,
            _flat(plan.free_space, plan.wall_height, False, material_tile_m("ceiling", plan.style)),
            "ceiling",
        ),
        "obstacles": (sides, caps, "obstacle"),
        "doors": (_door_leaves(plan), None, "door"),
        "signs": (signs, None, "sign_atlas"),
        "sign_backs": (_sign_backs(scene.sign_faces), None, "sign_back"),
    }
    parts = []
    for name in MESH_PARTS:
        quads, flat, material = built[name]
        vertices, faces, uv = _merge([quads, flat]) if flat is not None else quads
        if len(faces) == 0:
            continue
        if material == "sign_atlas":
            image = atlas
        else:
            image = material_texture(material, plan.style, seed=seed)
            material = f"floor_{plan.style.floor_pattern}" if material == "floor" else material
        caps_part = flat if name == "obstacles" else None
        group = groups if name == "obstacles" else None
        parts.append(MeshPart(name, material, vertices, faces, uv, image, quads, caps_part, group))
    return parts


def build_scene_mesh(scene: Scene, labels: bool = False) -> trimesh.Scene:
    """The textured mesh of ``scene``, in the world frame (z up), one named geometry per part.

    Args:
        scene: floor plan and sign faces.
        labels: draw place names beside the arrows on the signs (the paper's signs carry arrows only).
    """
    result = trimesh.Scene()
    for part in scene_parts(scene, labels):
        pbr = trimesh.visual.material.PBRMaterial(
            name=part.material,
            baseColorTexture=Image.fromarray(part.image),
            metallicFactor=0.0,
            roughnessFactor=0.6 if part.name == "signs" else 0.9,
        )
        mesh = trimesh.Trimesh(
            vertices=part.vertices,
            faces=part.faces,
            visual=trimesh.visual.TextureVisuals(uv=part.uv, material=pbr),
            process=False,
        )
        result.add_geometry(mesh, geom_name=part.name, node_name=part.name)
    return result


def _quads(corners: np.ndarray, uv: np.ndarray) -> Part:
    """Quads from corners (N, 4, 3) in counter-clockwise order seen from the front, and their uv (N, 4, 2)."""
    n = len(corners)
    base = 4 * np.arange(n)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
    return (
        corners.reshape(-1, 3).astype(np.float64),
        faces.astype(np.int64),
        uv.reshape(-1, 2).astype(np.float64),
    )


def _merge(parts: list[Part]) -> Part:
    parts = [p for p in parts if len(p[1])]
    if not parts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 2))
    offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    return (
        np.concatenate([p[0] for p in parts]),
        np.concatenate([p[1] + o for p, o in zip(parts, offsets, strict=True)]),
        np.concatenate([p[2] for p in parts]),
    )


def _extrude(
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
    return _quads(corners, uv)


def _along_ring(segments: np.ndarray) -> np.ndarray:
    """Distance along its ring of each segment's start; a ring restarts where a segment leaves a gap."""
    lengths = np.hypot(*(segments[:, 2:] - segments[:, :2]).T)
    starts = np.ones(len(segments), dtype=bool)
    starts[1:] = np.any(np.abs(segments[1:, :2] - segments[:-1, 2:]) > 1e-9, axis=1)
    cumulative = np.cumsum(lengths) - lengths
    ring_start = np.maximum.accumulate(np.where(starts, np.arange(len(segments)), 0))
    return cumulative - cumulative[ring_start]


def _walls(plan: FloorPlan) -> tuple[Part, Part]:
    """(walls, door frames): a quad per wall segment facing the free space (on each segment's left)."""
    segments = wall_segments(plan)
    along = _along_ring(segments)
    keep = np.hypot(*(segments[:, 2:] - segments[:, :2]).T) > 1e-9
    segments, along = segments[keep], along[keep]
    lengths = np.hypot(*(segments[:, 2:] - segments[:, :2]).T)
    # Reversed segments face their right, i.e. the free space; negated distances keep u running left to right.
    reversed_segments, reversed_along = segments[:, [2, 3, 0, 1]], -(along + lengths)
    jamb = _jamb_mask(segments, plan.doors)
    walls = _extrude(
        reversed_segments[~jamb],
        reversed_along[~jamb],
        0.0,
        plan.wall_height,
        material_tile_m("wall", plan.style),
    )
    frames = _extrude(
        reversed_segments[jamb],
        reversed_along[jamb],
        0.0,
        plan.wall_height,
        material_tile_m("door_frame", plan.style),
    )
    return walls, frames


def _jamb_mask(segments: np.ndarray, doors: tuple[Door, ...]) -> np.ndarray:
    """True for wall segments inside an open door's opening: short, across the wall, within its rectangle."""
    mask = np.zeros(len(segments), dtype=bool)
    direction = segments[:, 2:] - segments[:, :2]
    lengths = np.hypot(*direction.T)
    mid = (segments[:, :2] + segments[:, 2:]) / 2.0
    for door in doors:
        across = heading_vector(door.heading)
        offset = mid - np.asarray(door.position)
        along_door = np.abs(offset @ across)
        sideways = np.abs(offset @ np.array([-across[1], across[0]]))
        parallel = np.abs(direction @ across) > 0.9 * lengths
        mask |= (
            parallel
            & (lengths <= door.depth + 0.05)
            & (along_door <= door.depth / 2.0 + 0.05)
            & (sideways <= door.width / 2.0 + 0.05)
        )
    return mask


def _triangulate(polygon: Polygon) -> tuple[np.ndarray, np.ndarray]:
    """Counter-clockwise triangles (vertices (N, 2), faces (M, 3)) covering ``polygon``."""
    vertices, faces = trimesh.creation.triangulate_polygon(polygon, engine="earcut")
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    faces = np.where((cross < 0)[:, None], faces[:, [0, 2, 1]], faces)
    return np.asarray(vertices, dtype=np.float64), faces[np.abs(cross) > 1e-12]


def _polygons(geometry: shapely.Geometry) -> list[Polygon]:
    return [
        orient(g, sign=1.0)
        for g in getattr(geometry, "geoms", [geometry])
        if isinstance(g, Polygon) and g.area > 0
    ]


def _flat(geometry: shapely.Geometry, z: float, up: bool, tile: tuple[float, float]) -> Part:
    """The (multi)polygon triangulated at height ``z``, facing up or down, with world-scaled uv."""
    parts = []
    for polygon in _polygons(geometry):
        vertices, faces = _triangulate(polygon)
        faces = faces if up else faces[:, [0, 2, 1]]
        parts.append(
            (np.column_stack([vertices, np.full(len(vertices), z)]), faces, vertices / np.asarray(tile))
        )
    return _merge(parts)


def _obstacles(plan: FloorPlan) -> tuple[Part, Part, np.ndarray]:
    """(sides, caps, groups) of the obstacles: footprints extruded to their heights, a cap on each one lower
    than the ceiling (a cap under the ceiling would never be seen), and the polygon each side quad belongs to."""
    tile = material_tile_m("obstacle", plan.style)
    sides, caps, groups = [], [], []
    group = 0
    for obstacle in plan.obstacles:
        height = min(obstacle.height, plan.wall_height)
        if height <= 0:
            continue
        for polygon in _polygons(obstacle.polygon):
            for ring in (polygon.exterior, *polygon.interiors):
                xy = np.asarray(ring.coords)
                segments = np.column_stack([xy[:-1], xy[1:]])
                segments = segments[np.hypot(*(segments[:, 2:] - segments[:, :2]).T) > 1e-9]
                sides.append(_extrude(segments, _along_ring(segments), 0.0, height, tile))
                groups.append(np.full(len(segments), group))
            if height < plan.wall_height - 1e-6:
                caps.append(_flat(polygon, height, True, tile))
            group += 1
    return _merge(sides), _merge(caps), np.concatenate(groups) if groups else np.zeros(0, dtype=np.int64)


def _vertical_quad(
    center: np.ndarray, normal_heading: float, width: float, z0: float, z1: float
) -> np.ndarray:
    """Corners (4, 3) of a vertical rectangle facing ``normal_heading``: left-bottom, right-bottom, right-top,
    left-top as a reader in front of it sees them (counter-clockwise from the front)."""
    right = np.append(heading_vector(face_right_heading(normal_heading)), 0.0) * (width / 2.0)
    bottom = np.array([center[0], center[1], z0])
    top = np.array([center[0], center[1], z1])
    return np.stack([bottom - right, bottom + right, top + right, top - right])


def _door_leaves(plan: FloorPlan) -> Part:
    """A door-leaf quad 1 cm in front of the wall face on each side of a closed door that has free space."""
    corners, uv = [], []
    height = min(DOOR_LEAF_HEIGHT_M, plan.wall_height - 0.05)
    for door in plan.closed_doors:
        leaves = max(1, round(door.width / DOOR_LEAF_WIDTH_M))
        for side in (1.0, -1.0):
            normal = side * heading_vector(door.heading)
            distance = _wall_face_distance(plan, door, normal)
            if distance is None:
                continue
            center = np.asarray(door.position) + normal * (distance + DOOR_LEAF_OFFSET_M)
            corners.append(_vertical_quad(center, heading_of(normal), door.width, 0.0, height))
            uv.append([(0.0, 0.0), (leaves, 0.0), (leaves, 1.0), (0.0, 1.0)])
    if not corners:
        return _merge([])
    return _quads(np.asarray(corners), np.asarray(uv, dtype=np.float64))


def _wall_face_distance(plan: FloorPlan, door: Door, normal: np.ndarray) -> float | None:
    """Distance from a closed door's centre along ``normal`` to where the free space begins, or None."""
    reach = door.depth + 0.1
    start = np.asarray(door.position, dtype=np.float64)
    inside = LineString([start, start + normal * reach]).intersection(plan.free_space)
    lines = [g for g in getattr(inside, "geoms", [inside]) if isinstance(g, LineString) and g.length > 1e-6]
    if not lines:
        return None
    distance = min(float(np.min((np.asarray(g.coords) - start) @ normal)) for g in lines)
    return max(distance, 0.0) if distance <= door.depth + 0.05 else None


def _signs(faces: tuple[SignFace, ...], labels: bool, px_per_m: float) -> tuple[Part, np.ndarray]:
    """Sign quads (:func:`sign_face_corners`) textured from one atlas of all face images, and the atlas."""
    if not faces:
        return _merge([]), np.zeros((1, 1, 3), dtype=np.uint8)
    images = [sign_face_image(f, px_per_m=px_per_m, labels=labels) for f in faces]
    atlas, offsets = _pack(images)
    atlas_h, atlas_w = atlas.shape[:2]
    corners, uv = sign_face_corners(faces), []
    for image, (x0, y0) in zip(images, offsets, strict=True):
        u0, u1 = x0 / atlas_w, (x0 + image.shape[1]) / atlas_w
        v_top, v_bottom = 1.0 - y0 / atlas_h, 1.0 - (y0 + image.shape[0]) / atlas_h
        uv.append([(u0, v_bottom), (u1, v_bottom), (u1, v_top), (u0, v_top)])
    return _quads(corners, np.asarray(uv)), atlas


def sign_face_corners(faces: tuple[SignFace, ...]) -> np.ndarray:
    """Corners (F, 4, 3) of each face's quad as drawn: left-bottom, right-bottom, right-top, left-top as its
    reader sees them. Two faces hung back to back are drawn half of ``SIGN_BACK_OFFSET_M`` in front of their
    common plane, so that each is seen only from its own side, by any renderer."""
    corners = []
    for face in faces:
        half = face.height / 2.0
        center = np.asarray(face.center[:2], dtype=np.float64)
        if any(_back_to_back(face, other) for other in faces if other is not face):
            center = center + heading_vector(face.normal_heading) * (SIGN_BACK_OFFSET_M / 2.0)
        corners.append(
            _vertical_quad(
                center, face.normal_heading, face.width, face.center[2] - half, face.center[2] + half
            )
        )
    return np.asarray(corners, dtype=np.float64).reshape(-1, 4, 3)


def _pack(images: list[np.ndarray]) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Shelf-pack images (tallest first) into a power-of-two atlas; returns it and each image's top-left (x, y)."""
    pad = _ATLAS_PAD_PX
    sizes = [(im.shape[1] + 2 * pad, im.shape[0] + 2 * pad) for im in images]
    area = sum(w * h for w, h in sizes)
    width = 1 << max(6, math.ceil(math.log2(max(max(w for w, _ in sizes), math.sqrt(area * 1.2)))))
    order = sorted(range(len(images)), key=lambda i: (-sizes[i][1], i))
    positions: list[tuple[int, int]] = [(0, 0)] * len(images)
    x = y = shelf = 0
    for i in order:
        w, h = sizes[i]
        if x + w > width:
            x, y, shelf = 0, y + shelf, 0
        positions[i] = (x, y)
        x, shelf = x + w, max(shelf, h)
    height = 1 << max(6, math.ceil(math.log2(y + shelf)))
    atlas = np.empty((height, width, 3), dtype=np.uint8)
    atlas[:] = SIGN_COLOR_RGB
    for image, (x, y) in zip(images, positions, strict=True):
        padded = np.pad(image, ((pad, pad), (pad, pad), (0, 0)), mode="edge")  # no bleeding when filtered
        atlas[y : y + padded.shape[0], x : x + padded.shape[1]] = padded
    return atlas, [(x + pad, y + pad) for x, y in positions]


def _sign_backs(faces: tuple[SignFace, ...]) -> Part:
    """Plain panels behind hanging faces, except where another face hangs back to back with it."""
    corners = []
    for face in faces:
        if face.mount != "hanging" or any(_back_to_back(face, other) for other in faces if other is not face):
            continue
        normal = heading_vector(face.normal_heading)
        center = np.asarray(face.center[:2]) - normal * SIGN_BACK_OFFSET_M
        half = face.height / 2.0
        corners.append(
            _vertical_quad(
                center,
                face.normal_heading + math.pi,
                face.width,
                face.center[2] - half,
                face.center[2] + half,
            )
        )
    if not corners:
        return _merge([])
    uv = np.broadcast_to(np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]), (len(corners), 4, 2))
    return _quads(np.asarray(corners), uv)


def _back_to_back(face: SignFace, other: SignFace) -> bool:
    close = np.linalg.norm(np.subtract(face.center, other.center)) < 0.1
    return bool(close and math.cos(face.normal_heading - other.normal_heading) < -0.9)
