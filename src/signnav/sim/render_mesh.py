"""The general renderer: one 3-D ray per pixel through Embree (``embreex``), for any triangle mesh.

It renders a signnav scene from the same parts as :mod:`signnav.sim.render_fast` (so the two agree), or any
``.glb`` / mesh made elsewhere (a scan, a model from Blender): textured geometry samples its base-colour
texture at the hit's texture coordinates, coloured geometry takes its colour, the rest is grey. Texturing and
light are :mod:`signnav.sim.shading`'s. The ray parameter is the depth along the optical axis (see
:mod:`signnav.sim.camera`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
import trimesh
from embreex import mesh_construction, rtcore_scene

from signnav.errors import SignnavError
from signnav.scenes.mesh import MeshPart, scene_parts
from signnav.scenes.semantics import Scene
from signnav.sim.camera import CameraConfig, camera_basis
from signnav.sim.renderer import RENDER_SIGN_PX_PER_M
from signnav.sim.shading import (
    SIGN_MIN_BRIGHTNESS,
    TextureBank,
    Textures,
    brightness,
    footprint_texels,
    incidence,
    mip_level,
    write_texel,
)

GREY_RGB = (160, 160, 160)
# glTF is y up; signnav's world is z up (x east, y north).
GLTF_TO_WORLD = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


class MeshSurfaces(NamedTuple):
    """What shading a hit needs of the triangle it hit, passed to compiled code as one argument.

    Attributes:
        normals: (M, 3) unit normals, counter-clockwise winding.
        face_uv: (M, 6) texture coordinates of the three corners.
        face_texture: (M,) int64 texture of each triangle.
        texels_per_m: (M,) level-0 texel density of each triangle.
        textures: the texture bank's arrays.
    """

    normals: np.ndarray
    face_uv: np.ndarray
    face_texture: np.ndarray
    texels_per_m: np.ndarray
    textures: Textures


class MeshRenderer:
    """RGB-D images of a triangle mesh from any pose, by Embree.

    Args:
        vertices: (N, 3) world frame, z up, the floor at z = 0.
        faces: (M, 3) vertex indices.
        uv: (N, 2) texture coordinates (v up), or None.
        face_texture: (M,) index into ``images`` of each face's texture.
        images: the textures, (H, W, 3) uint8 each.
        camera: image size, field of view, camera height, depth clip.
        min_brightness: per texture, a floor under its brightness.
    """

    def __init__(
        self,
        vertices: np.ndarray,
        faces: np.ndarray,
        uv: np.ndarray | None,
        face_texture: np.ndarray,
        images: list[np.ndarray],
        camera: CameraConfig | None = None,
        min_brightness: list[float] | None = None,
    ) -> None:
        self.camera = camera or CameraConfig()
        vertices = np.asarray(vertices, dtype=np.float64)
        faces = np.asarray(faces, dtype=np.int64)
        if len(faces) == 0:
            raise SignnavError("the mesh holds no triangles")
        corners = vertices[faces]
        normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        area2 = np.linalg.norm(normal, axis=1)
        keep = area2 > 1e-12
        corners, faces, normal, area2 = corners[keep], faces[keep], normal[keep], area2[keep]
        face_texture = np.asarray(face_texture, dtype=np.int64)[keep]
        self.bank = TextureBank(images, min_brightness)
        self.normals = np.ascontiguousarray(normal / area2[:, None])
        if uv is None:
            uv = np.zeros((len(vertices), 2))
        face_uv = np.asarray(uv, dtype=np.float64)[faces]  # (M, 3, 2)
        self.face_uv = np.ascontiguousarray(face_uv.reshape(-1, 6))
        e1, e2 = face_uv[:, 1] - face_uv[:, 0], face_uv[:, 2] - face_uv[:, 0]
        uv_area2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) * (
            self.bank.widths[face_texture] * self.bank.heights[face_texture]
        )
        self.texels_per_m = np.sqrt(uv_area2 / area2)
        self.face_texture = np.ascontiguousarray(face_texture)
        self.triangle_count = len(faces)
        self._surfaces = MeshSurfaces(
            self.normals, self.face_uv, self.face_texture, self.texels_per_m, self.bank.arrays()
        )
        self._scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(self._scene, corners.astype(np.float32))

    @classmethod
    def from_scene(
        cls,
        scene: Scene,
        camera: CameraConfig | None = None,
        labels: bool = False,
        sign_px_per_m: float = RENDER_SIGN_PX_PER_M,
    ) -> MeshRenderer:
        """The renderer of a signnav scene, from the same parts (and textures) as the fast renderer."""
        return cls._from_parts(scene_parts(scene, labels=labels, sign_px_per_m=sign_px_per_m), camera)

    @classmethod
    def _from_parts(cls, parts: list[MeshPart], camera: CameraConfig | None) -> MeshRenderer:
        vertices, faces, uv, textures, offset = [], [], [], [], 0
        for tex, part in enumerate(parts):
            vertices.append(part.vertices)
            faces.append(part.faces + offset)
            uv.append(part.uv)
            textures.append(np.full(len(part.faces), tex))
            offset += len(part.vertices)
        return cls(
            np.concatenate(vertices),
            np.concatenate(faces),
            np.concatenate(uv),
            np.concatenate(textures),
            [p.image for p in parts],
            camera,
            [SIGN_MIN_BRIGHTNESS if p.name == "signs" else 0.0 for p in parts],
        )

    @classmethod
    def from_trimesh(
        cls, mesh: trimesh.Trimesh | trimesh.Scene, camera: CameraConfig | None = None
    ) -> MeshRenderer:
        """The renderer of any trimesh mesh or scene, already in signnav's world frame (z up)."""
        geometries = []
        if isinstance(mesh, trimesh.Scene):
            for node in mesh.graph.nodes_geometry:
                transform, name = mesh.graph[node]
                geometry = mesh.geometry[name]
                if isinstance(geometry, trimesh.Trimesh) and len(geometry.faces):
                    geometries.append((geometry, transform))
        elif isinstance(mesh, trimesh.Trimesh):
            geometries.append((mesh, np.eye(4)))
        vertices, faces, uv, textures, images, offset = [], [], [], [], [], 0
        for geometry, transform in geometries:
            image, coords = _texture_of(geometry)
            images.append(image)
            vertices.append(trimesh.transform_points(geometry.vertices, transform))
            faces.append(np.asarray(geometry.faces) + offset)
            uv.append(coords if coords is not None else np.zeros((len(geometry.vertices), 2)))
            textures.append(np.full(len(geometry.faces), len(images) - 1))
            offset += len(geometry.vertices)
        if not faces:
            raise SignnavError("the mesh holds no triangles")
        return cls(
            np.concatenate(vertices),
            np.concatenate(faces),
            np.concatenate(uv),
            np.concatenate(textures),
            images,
            camera,
        )

    @classmethod
    def from_glb(
        cls, path: str | os.PathLike[str], camera: CameraConfig | None = None, y_up: bool = True
    ) -> MeshRenderer:
        """The renderer of a ``.glb`` / ``.gltf`` / ``.obj`` / ``.ply`` file; glTF files are y up
        (``y_up``)."""
        path = Path(path)
        if not path.is_file():
            raise SignnavError(f"{path}: no such mesh file")
        try:
            loaded = trimesh.load_scene(path, process=False)
        except Exception as error:  # trimesh raises many kinds on a damaged file
            raise SignnavError(f"{path}: not a readable mesh ({type(error).__name__}: {error})") from error
        if y_up:
            loaded.apply_transform(GLTF_TO_WORLD)
        return cls.from_trimesh(loaded, camera)

    def render(
        self,
        pose: np.ndarray,
        window: tuple[float, float, float, float] | None = None,
        size: tuple[int, int] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and depth (H, W) float32 from ``pose`` (x, y, heading); see
        FastRenderer.render."""
        cam = self.camera
        cols, rows, focal = cam.window_slopes(window, size)
        pose = np.asarray(pose, dtype=np.float64)
        forward, right = camera_basis(float(pose[2]))
        directions = np.empty((len(rows), len(cols), 3), dtype=np.float32)
        directions[..., 0] = forward[0] + cols[None, :] * right[0]
        directions[..., 1] = forward[1] + cols[None, :] * right[1]
        directions[..., 2] = rows[:, None]
        directions = directions.reshape(-1, 3)
        origins = np.empty_like(directions)
        origins[:] = (pose[0], pose[1], cam.height_m)
        hits = self._scene.run(origins, directions, output=1)
        rgb = np.empty((len(rows), len(cols), 3), dtype=np.uint8)
        depth = np.empty((len(rows), len(cols)), dtype=np.float32)
        _shade_hits(
            self._surfaces,
            hits["primID"],
            hits["u"],
            hits["v"],
            hits["tfar"],
            directions,
            focal,
            cam.max_depth,
            rgb,
            depth,
        )
        return rgb, depth


def _texture_of(geometry: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray | None]:
    """(texture image, per-vertex uv or None) of a trimesh geometry: its base-colour texture, or its
    colour."""
    visual = geometry.visual
    if isinstance(visual, trimesh.visual.TextureVisuals) and visual.uv is not None:
        material = visual.material
        image = getattr(material, "baseColorTexture", None) or getattr(material, "image", None)
        if image is not None:
            return np.asarray(image.convert("RGB")), np.asarray(visual.uv, dtype=np.float64)
        color = getattr(material, "baseColorFactor", None)
        if color is None:
            color = getattr(material, "main_color", None)
        if color is not None:
            return np.asarray(color[:3], dtype=np.uint8).reshape(1, 1, 3), None
    if isinstance(visual, trimesh.visual.ColorVisuals) and visual.kind is not None:
        return np.asarray(visual.main_color[:3], dtype=np.uint8).reshape(1, 1, 3), None
    return np.asarray(GREY_RGB, dtype=np.uint8).reshape(1, 1, 3), None


@numba.njit(cache=True)
def _shade_hits(surfaces, prim, bu, bv, tfar, directions, focal, max_depth, rgb, depth) -> None:
    """Shade Embree's hits (triangle ``prim``, barycentric ``bu``, ``bv``, depth ``tfar``, -1: none) of the
    rays ``directions`` (row after row of the image) into ``rgb`` and ``depth``."""
    face_uv = surfaces.face_uv
    textures = surfaces.textures
    height = rgb.shape[0]
    width = rgb.shape[1]
    for k in range(prim.shape[0]):
        r = k // width
        c = k - r * width
        f = prim[k]
        if f < 0 or r >= height:
            for ch in range(3):
                rgb[r, c, ch] = 0
            depth[r, c] = max_depth
            continue
        t = tfar[k]
        a = bu[k]
        b = bv[k]
        w = 1.0 - a - b
        u = w * face_uv[f, 0] + a * face_uv[f, 2] + b * face_uv[f, 4]
        v = w * face_uv[f, 1] + a * face_uv[f, 3] + b * face_uv[f, 5]
        dx = directions[k, 0]
        dy = directions[k, 1]
        dz = directions[k, 2]
        nx = surfaces.normals[f, 0]
        ny = surfaces.normals[f, 1]
        nz = surfaces.normals[f, 2]
        if dx * nx + dy * ny + dz * nz > 0:
            nx, ny, nz = -nx, -ny, -nz
        tex = surfaces.face_texture[f]
        level = mip_level(
            textures,
            tex,
            footprint_texels(t, focal, surfaces.texels_per_m[f], incidence(nx, ny, nz, dx, dy, dz)),
        )
        light = brightness(textures, tex, nx, ny, nz, t)
        write_texel(textures, tex, level, u, v, light, rgb, r, c)
        depth[r, c] = t if t < max_depth else max_depth
