"""The 3-D scene: a textured triangle mesh built from a Scene's floor plan and sign faces.

:func:`build_scene_mesh` returns a ``trimesh.Scene`` in the world frame of :mod:`signnav.geometry` (z up),
with one geometry per material kind, each named after its part (``MESH_PARTS``):

- ``walls``: a vertical quad per wall segment, from the floor to ``wall_height``, facing the free space;
- ``door_frames``: the wall segments inside an open door's opening (its jambs), in the door-frame material;
- ``floor`` and ``ceiling``: the free space triangulated at z = 0 (facing up) and at ``wall_height`` (down);
- ``obstacles``: footprints extruded to their heights (sides and a top cap);
- ``doors``: a door-leaf quad 1 cm in front of the wall for each closed door, on each side with free space;
- ``signs``: a quad per sign face, textured from one atlas of
  :func:`~signnav.scenes.textures.sign_face_image`;
- ``sign_backs``: a plain panel 1 cm behind each hanging face that has no face back to back with it.

Faces wind counter-clockwise seen from the side they face. Texture coordinates follow trimesh's convention
(v up, the image's bottom row at v = 0). Walls, floors, ceilings and obstacles have world-scaled coordinates
(metres over the material's tile size, ``MATERIAL_TILE_M``), so their textures tile; a sign's texture runs
left to right along ``normal_heading + pi / 2`` and top to bottom along -z, so it reads correctly from the
front. The same Scene always gives the same mesh. The pieces are :mod:`signnav.scenes.mesh_geometry`'s, the
signs :mod:`signnav.scenes.mesh_signs`'s.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import trimesh
from PIL import Image
from shapely.geometry import LineString

from signnav.geometry import heading_of, heading_vector
from signnav.scenes.floorplan import Door, FloorPlan, wall_segments
from signnav.scenes.mesh_geometry import (
    Part,
    along_ring,
    extrude,
    flat_part,
    merge_parts,
    polygons_of,
    quad_part,
    vertical_quad,
)
from signnav.scenes.mesh_signs import SIGN_ATLAS_PX_PER_M, sign_backs, sign_quads
from signnav.scenes.semantics import Scene
from signnav.scenes.textures import material_texture, material_tile_m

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
DOOR_LEAF_HEIGHT_M = 2.1
DOOR_LEAF_WIDTH_M = 0.95
DOOR_LEAF_OFFSET_M = 0.01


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
        quads: the part's vertical quads as (vertices, faces, uv) of whole quads (four corners each,
            left-bottom, right-bottom, right-top, left-top seen from the front), for renderers that use the
            2.5-D structure; the part's other triangles (obstacle caps) are the rest of ``faces``.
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
    signs, atlas = sign_quads(scene.sign_faces, labels, sign_px_per_m)
    sides, caps, groups = _obstacles(plan)
    empty = merge_parts([])
    built = {
        "walls": (walls, None, "wall"),
        "door_frames": (frames, None, "door_frame"),
        "floor": (
            empty,
            flat_part(plan.free_space, 0.0, True, material_tile_m("floor", plan.style)),
            "floor",
        ),
        "ceiling": (
            empty,
            flat_part(plan.free_space, plan.wall_height, False, material_tile_m("ceiling", plan.style)),
            "ceiling",
        ),
        "obstacles": (sides, caps, "obstacle"),
        "doors": (_door_leaves(plan), None, "door"),
        "signs": (signs, None, "sign_atlas"),
        "sign_backs": (sign_backs(scene.sign_faces), None, "sign_back"),
    }
    parts = []
    for name in MESH_PARTS:
        quads, flat, material = built[name]
        vertices, faces, uv = merge_parts([quads, flat]) if flat is not None else quads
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


def _walls(plan: FloorPlan) -> tuple[Part, Part]:
    """(walls, door frames): a quad per wall segment facing the free space (on each segment's left)."""
    segments = wall_segments(plan)
    along = along_ring(segments)
    keep = np.hypot(*(segments[:, 2:] - segments[:, :2]).T) > 1e-9
    segments, along = segments[keep], along[keep]
    lengths = np.hypot(*(segments[:, 2:] - segments[:, :2]).T)
    # Reversed segments face their right, i.e. the free space; negated distances keep u running left to right.
    reversed_segments, reversed_along = segments[:, [2, 3, 0, 1]], -(along + lengths)
    jamb = _jamb_mask(segments, plan.doors)
    walls = extrude(
        reversed_segments[~jamb],
        reversed_along[~jamb],
        0.0,
        plan.wall_height,
        material_tile_m("wall", plan.style),
    )
    frames = extrude(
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


def _obstacles(plan: FloorPlan) -> tuple[Part, Part, np.ndarray]:
    """(sides, caps, groups) of the obstacles: footprints extruded to their heights, a cap on each one lower
    than the ceiling (a cap under the ceiling would never be seen), and the polygon each side quad belongs
    to."""
    tile = material_tile_m("obstacle", plan.style)
    sides, caps, groups = [], [], []
    group = 0
    for obstacle in plan.obstacles:
        height = min(obstacle.height, plan.wall_height)
        if height <= 0:
            continue
        for polygon in polygons_of(obstacle.polygon):
            for ring in (polygon.exterior, *polygon.interiors):
                xy = np.asarray(ring.coords)
                segments = np.column_stack([xy[:-1], xy[1:]])
                segments = segments[np.hypot(*(segments[:, 2:] - segments[:, :2]).T) > 1e-9]
                sides.append(extrude(segments, along_ring(segments), 0.0, height, tile))
                groups.append(np.full(len(segments), group))
            if height < plan.wall_height - 1e-6:
                caps.append(flat_part(polygon, height, True, tile))
            group += 1
    return (
        merge_parts(sides),
        merge_parts(caps),
        np.concatenate(groups) if groups else np.zeros(0, dtype=np.int64),
    )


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
            corners.append(vertical_quad(center, heading_of(normal), door.width, 0.0, height))
            uv.append([(0.0, 0.0), (leaves, 0.0), (leaves, 1.0), (0.0, 1.0)])
    if not corners:
        return merge_parts([])
    return quad_part(np.asarray(corners), np.asarray(uv, dtype=np.float64))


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
