"""What both renderers share, so that they give the same picture: textures with mip levels, and the light.

A :class:`TextureBank` packs every texture of a scene, each with its chain of mip levels (2 x 2 box filter
down to one texel), into one flat array that compiled code samples. A pixel picks the level whose texels are
about the size of the pixel's footprint on the surface (from its depth, the focal length, the surface's texel
density and how obliquely it is seen), so far walls and floors do not shimmer and signs stay readable at any
distance. Sampling is nearest-texel on that level; textures tile (coordinates wrap).

The light is fixed in the world: ``LIGHT_DIRECTION`` from above and to one side, so that walls facing
different ways, the floor and the ceiling get different brightness and corners show. Brightness is
``AMBIENT + DIFFUSE * dot(normal, light)`` (the normal faces the viewer), dimmed with distance as
``1 / (1 + DISTANCE_FALLOFF * depth)``; a texture may have a floor under its brightness (signs are lit, as
real wayfinding signs are).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

LIGHT_DIRECTION = np.array([0.5, 0.7, 0.5]) / np.linalg.norm([0.5, 0.7, 0.5])
AMBIENT = 0.62
DIFFUSE = 0.38
DISTANCE_FALLOFF = 0.03
SIGN_MIN_BRIGHTNESS = 0.85
BACKGROUND_RGB = (0, 0, 0)
MAX_MIP_LEVELS = 16

_LX, _LY, _LZ = (float(v) for v in LIGHT_DIRECTION)


class Textures(NamedTuple):
    """A :class:`TextureBank`'s arrays, passed to compiled code as one argument (see its attributes).

    The compiled functions below read ``textures`` by field name, so any tuple with these fields will do.
    """

    texels: np.ndarray
    offset: np.ndarray
    level_width: np.ndarray
    level_height: np.ndarray
    levels: np.ndarray
    min_brightness: np.ndarray


class TextureBank:
    """Textures with their mip chains in one flat array.

    Attributes:
        texels: (N, 3) uint8, all levels of all textures.
        offset: (T, MAX_MIP_LEVELS) int64 index of each level's first texel.
        level_width, level_height: (T, MAX_MIP_LEVELS) int64 sizes of each level.
        levels: (T,) int64 number of levels of each texture.
        min_brightness: (T,) float64 floor under each texture's brightness (0 for lit materials).
    """

    def __init__(self, images: list[np.ndarray], min_brightness: list[float] | None = None) -> None:
        if not images:
            images = [np.zeros((1, 1, 3), dtype=np.uint8)]
        count = len(images)
        self.offset = np.zeros((count, MAX_MIP_LEVELS), dtype=np.int64)
        self.level_width = np.ones((count, MAX_MIP_LEVELS), dtype=np.int64)
        self.level_height = np.ones((count, MAX_MIP_LEVELS), dtype=np.int64)
        self.levels = np.zeros(count, dtype=np.int64)
        chunks, total = [], 0
        for t, image in enumerate(images):
            for level, mip in enumerate(mip_chain(image)[:MAX_MIP_LEVELS]):
                self.offset[t, level] = total
                self.level_height[t, level], self.level_width[t, level] = mip.shape[:2]
                chunks.append(mip.reshape(-1, 3))
                total += mip.shape[0] * mip.shape[1]
                self.levels[t] = level + 1
        self.texels = np.ascontiguousarray(np.concatenate(chunks), dtype=np.uint8)
        self.min_brightness = np.asarray(
            min_brightness if min_brightness is not None else [0.0] * count, dtype=np.float64
        )
        if len(self.min_brightness) != count:
            raise ValueError("TextureBank: one min_brightness per image")
        self.widths = self.level_width[:, 0].astype(np.float64)
        self.heights = self.level_height[:, 0].astype(np.float64)

    def arrays(self) -> Textures:
        """The arrays the compiled samplers take."""
        return Textures(
            self.texels,
            self.offset,
            self.level_width,
            self.level_height,
            self.levels,
            self.min_brightness,
        )


def mip_chain(image: np.ndarray) -> list[np.ndarray]:
    """``image`` and its 2 x 2 box-filtered halvings down to one texel (odd edges drop their last row or
    column)."""
    image = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
    chain = [image]
    current = image.astype(np.float32)
    while current.shape[0] > 1 or current.shape[1] > 1:
        h, w = max(1, current.shape[0] // 2), max(1, current.shape[1] // 2)
        rows = current[: 2 * h] if current.shape[0] > 1 else np.repeat(current, 2, axis=0)
        both = rows[:, : 2 * w] if current.shape[1] > 1 else np.repeat(rows, 2, axis=1)
        current = both.reshape(h, 2, w, 2, 3).mean(axis=(1, 3))
        chain.append(np.rint(current).astype(np.uint8))
    return chain


@numba.njit(cache=True, inline="always")
def mip_level(textures: Textures, tex: int, footprint: float) -> int:
    """The mip level of texture ``tex`` whose texels match a pixel ``footprint`` level-0 texels wide."""
    level = 0
    f = footprint
    last = textures.levels[tex] - 1
    while f >= 2.0 and level < last:
        f *= 0.5
        level += 1
    return level


@numba.njit(cache=True, inline="always")
def brightness(textures: Textures, tex: int, nx: float, ny: float, nz: float, depth: float) -> float:
    """The light on a surface of texture ``tex`` with unit normal (nx, ny, nz) facing the viewer, at
    ``depth``."""
    value = (AMBIENT + DIFFUSE * (nx * _LX + ny * _LY + nz * _LZ)) / (1.0 + DISTANCE_FALLOFF * depth)
    floor = textures.min_brightness[tex]
    return floor if value < floor else value


@numba.njit(cache=True, inline="always")
def write_texel(
    textures: Textures,
    tex: int,
    level: int,
    u: float,
    v: float,
    light: float,
    out: np.ndarray,
    row: int,
    col: int,
) -> None:
    """Write texture ``tex``'s texel at (u, v) (v up, wrapping) on ``level``, times ``light``, into
    out[row, col]."""
    w = textures.level_width[tex, level]
    h = textures.level_height[tex, level]
    ix = int((u - math.floor(u)) * w)
    iy = int((1.0 - (v - math.floor(v))) * h)
    if ix >= w:
        ix = w - 1
    if iy >= h:
        iy = h - 1
    k = textures.offset[tex, level] + iy * w + ix
    for c in range(3):
        value = textures.texels[k, c] * light
        out[row, col, c] = 255 if value >= 255.0 else np.uint8(value + 0.5)


@numba.njit(cache=True, inline="always")
def incidence(nx: float, ny: float, nz: float, dx: float, dy: float, dz: float) -> float:
    """|cos| of the angle between a ray (dx, dy, dz) and a surface normal, as both renderers measure it: in
    the floor plane for a vertical surface (so that it is one value down a whole column), in 3-D otherwise."""
    if abs(nz) < 0.5:
        return abs(nx * dx + ny * dy) / math.sqrt(dx * dx + dy * dy)
    return abs(nx * dx + ny * dy + nz * dz) / math.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True, inline="always")
def footprint_texels(depth: float, focal_px: float, texels_per_m: float, cos_incidence: float) -> float:
    """A pixel's footprint in texels on a surface at ``depth``, seen at ``cos_incidence`` to its normal."""
    c = abs(cos_incidence)
    if c < 0.2:
        c = 0.2
    return depth / focal_px * texels_per_m / c
