"""The signs of a scene's mesh (:mod:`signnav.scenes.mesh`): a quad per sign face, textured from one atlas of
the faces' images (:func:`~signnav.scenes.textures.sign_face_image`), and a plain panel behind each hanging
face.

A sign's texture runs left to right along ``normal_heading + pi / 2`` and top to bottom along -z, so it reads
correctly from the front.
"""

from __future__ import annotations

import math

import numpy as np

from signnav.geometry import heading_vector
from signnav.scenes.mesh_geometry import Part, merge_parts, quad_part, vertical_quad
from signnav.scenes.semantics import SignFace
from signnav.scenes.textures import SIGN_COLOR_RGB, sign_face_image

SIGN_ATLAS_PX_PER_M = 128.0
SIGN_BACK_OFFSET_M = 0.01
_ATLAS_PAD_PX = 2


def sign_quads(faces: tuple[SignFace, ...], labels: bool, px_per_m: float) -> tuple[Part, np.ndarray]:
    """Sign quads (:func:`sign_face_corners`) textured from one atlas of all face images, and the atlas."""
    if not faces:
        return merge_parts([]), np.zeros((1, 1, 3), dtype=np.uint8)
    images = [sign_face_image(f, px_per_m=px_per_m, labels=labels) for f in faces]
    atlas, offsets = _pack(images)
    atlas_h, atlas_w = atlas.shape[:2]
    corners, uv = sign_face_corners(faces), []
    for image, (x0, y0) in zip(images, offsets, strict=True):
        u0, u1 = x0 / atlas_w, (x0 + image.shape[1]) / atlas_w
        v_top, v_bottom = 1.0 - y0 / atlas_h, 1.0 - (y0 + image.shape[0]) / atlas_h
        uv.append([(u0, v_bottom), (u1, v_bottom), (u1, v_top), (u0, v_top)])
    return quad_part(corners, np.asarray(uv)), atlas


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
            vertical_quad(
                center, face.normal_heading, face.width, face.center[2] - half, face.center[2] + half
            )
        )
    return np.asarray(corners, dtype=np.float64).reshape(-1, 4, 3)


def _pack(images: list[np.ndarray]) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Shelf-pack images (tallest first) into a power-of-two atlas; returns it and each image's top-left
    (x, y)."""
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


def sign_backs(faces: tuple[SignFace, ...]) -> Part:
    """Plain panels behind hanging faces, except where another face hangs back to back with it."""
    corners = []
    for face in faces:
        if face.mount != "hanging" or any(_back_to_back(face, other) for other in faces if other is not face):
            continue
        normal = heading_vector(face.normal_heading)
        center = np.asarray(face.center[:2]) - normal * SIGN_BACK_OFFSET_M
        half = face.height / 2.0
        corners.append(
            vertical_quad(
                center,
                face.normal_heading + math.pi,
                face.width,
                face.center[2] - half,
                face.center[2] + half,
            )
        )
    if not corners:
        return merge_parts([])
    uv = np.broadcast_to(np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]), (len(corners), 4, 2))
    return quad_part(np.asarray(corners), uv)


def _back_to_back(face: SignFace, other: SignFace) -> bool:
    close = np.linalg.norm(np.subtract(face.center, other.center)) < 0.1
    return bool(close and math.cos(face.normal_heading - other.normal_heading) < -0.9)
