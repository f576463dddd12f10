"""The fast renderer's compiled kernels: an image column from the quads its ray crosses, then the floor and
ceiling in closed form; one frame, or many over all of numba's threads. See :mod:`signnav.sim.render_fast`.

Image rows are given by their slopes ``rows`` (top row first, falling evenly) and columns by theirs, as
:meth:`signnav.sim.camera.CameraConfig.window_slopes` gives them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from signnav.sim.render_fast_segments import (
    CAPTEX,
    CAPZ,
    GROUP,
    NX,
    NY,
    TEX,
    TPM,
    U0,
    U1,
    V0,
    V1,
    ZHI,
    ZLO,
    RayHits,
    Segments,
    trace_column,
)
from signnav.sim.shading import Textures, brightness, footprint_texels, incidence, mip_level, write_texel

MAX_HITS = 48


class ColumnScene(NamedTuple):
    """What the kernels read of a scene and the camera, passed as one argument: the fields of a
    :class:`~signnav.sim.render_fast_segments.Segments` and of a :class:`~signnav.sim.shading.Textures`,
    and then the flats and the camera's. The fields are side by side, not nested, because numba's parallel
    loops pass a tuple's fields in only one level deep; so the scene itself is what the segment walk and the
    texture samplers are given.

    Attributes:
        floats, ints, origin_x, origin_y, cell, nx, ny, cell_start, cell_items: the segments and their grid.
        texels, offset, level_width, level_height, levels, min_brightness: the textures.
        flats: (3, 4) rows (texture, 1 / tile width, 1 / tile height, texels per metre) of the floor, the
            ceiling and the obstacle caps; texture -1 where the scene has none.
        camera_height: the camera's height above the floor, metres.
        ceiling_height: the ceiling's height, metres.
        max_depth: depth is clipped here, metres.
    """

    floats: np.ndarray
    ints: np.ndarray
    origin_x: float
    origin_y: float
    cell: float
    nx: int
    ny: int
    cell_start: np.ndarray
    cell_items: np.ndarray
    texels: np.ndarray
    offset: np.ndarray
    level_width: np.ndarray
    level_height: np.ndarray
    levels: np.ndarray
    min_brightness: np.ndarray
    flats: np.ndarray
    camera_height: float
    ceiling_height: float
    max_depth: float

    @classmethod
    def of(
        cls,
        segments: Segments,
        textures: Textures,
        flats: np.ndarray,
        camera_height: float,
        ceiling_height: float,
        max_depth: float,
    ) -> ColumnScene:
        return cls(*segments, *textures, flats, camera_height, ceiling_height, max_depth)


class FlatRows(NamedTuple):
    """Per image row, what it sees past every quad, the same in every column: ``which`` flat (0 floor,
    1 ceiling, -1 none), at what ``depth``, in what ``light``."""

    which: np.ndarray
    depth: np.ndarray
    light: np.ndarray


@numba.njit(cache=True)
def render_one(scene, px, py, heading, cols, rows, focal, rgb, depth) -> None:
    """Render the frame from (px, py, heading) into ``rgb`` (H, W, 3) and ``depth`` (H, W)."""
    hits = RayHits(np.empty(MAX_HITS), np.empty(MAX_HITS), np.empty(MAX_HITS, dtype=np.int64))
    filled = np.empty(rows.shape[0], dtype=np.bool_)
    flat_which, flat_depth, flat_light = _flat_rows(scene, rows)
    flat = FlatRows(flat_which, flat_depth, flat_light)
    for col in range(cols.shape[0]):
        _render_column(scene, flat, px, py, heading, cols[col], rows, focal, rgb, depth, col, hits, filled)


@numba.njit(cache=True, parallel=True)
def render_batch(scene, poses, cols, rows, focal, rgb, depth) -> None:
    """Render the frames from poses (B, 3) into ``rgb`` (B, H, W, 3) and ``depth`` (B, H, W), in chunks of
    columns over numba's threads."""
    count = poses.shape[0]
    width = cols.shape[0]
    chunk = 16
    chunks_per_frame = (width + chunk - 1) // chunk
    # Built here, not returned by _flat_rows: numba's parallel loop takes in a named tuple only when it finds
    # the constructor call that made it.
    flat_which, flat_depth, flat_light = _flat_rows(scene, rows)
    flat = FlatRows(flat_which, flat_depth, flat_light)
    for job in numba.prange(count * chunks_per_frame):
        b = job // chunks_per_frame
        c0 = (job % chunks_per_frame) * chunk
        c1 = min(width, c0 + chunk)
        hits = RayHits(np.empty(MAX_HITS), np.empty(MAX_HITS), np.empty(MAX_HITS, dtype=np.int64))
        filled = np.empty(rows.shape[0], dtype=np.bool_)
        for col in range(c0, c1):
            _render_column(
                scene,
                flat,
                poses[b, 0],
                poses[b, 1],
                poses[b, 2],
                cols[col],
                rows,
                focal,
                rgb[b],
                depth[b],
                col,
                hits,
                filled,
            )


@numba.njit(cache=True)
def _flat_rows(scene, rows) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The fields of the :class:`FlatRows` of the image rows of slopes ``rows``."""
    flats = scene.flats
    cam_h = scene.camera_height
    n = rows.shape[0]
    which = np.full(n, -1, dtype=np.int64)
    depth = np.zeros(n)
    light = np.zeros(n)
    for r in range(n):
        yr = rows[r]
        if yr < 0 and flats[0, 0] >= 0:
            which[r] = 0
            depth[r] = cam_h / (-yr)
            light[r] = brightness(scene, int(flats[0, 0]), 0.0, 0.0, 1.0, depth[r])
        elif yr > 0 and flats[1, 0] >= 0:
            which[r] = 1
            depth[r] = (scene.ceiling_height - cam_h) / yr
            light[r] = brightness(scene, int(flats[1, 0]), 0.0, 0.0, -1.0, depth[r])
    return which, depth, light


@numba.njit(cache=True)
def _render_column(scene, flat, px, py, heading, xc, rows, focal, rgb, depth, col, hits, filled) -> None:
    """Column ``col`` (slope ``xc``) of the frame from (px, py, heading): its quads nearest first, each
    pixel taking the first that covers it, then the floor and ceiling where none does."""
    # The quads are drawn here, not in a function called per hit: such calls, passing the whole scene, made
    # frames about 15 % slower.
    seg = scene.floats
    cam_h = scene.camera_height
    dx = math.cos(heading) + xc * math.sin(heading)
    dy = math.sin(heading) - xc * math.cos(heading)
    nrows = rows.shape[0]
    n = trace_column(scene, px, py, dx, dy, hits, cam_h, rows[0], rows[nrows - 1])
    row_step = (rows[nrows - 1] - rows[0]) / (nrows - 1) if nrows > 1 else -1.0
    for r in range(nrows):
        filled[r] = False
    for k in range(n):
        i = hits.segment[k]
        t = hits.t[k]
        zlo = seg[i, ZLO]
        zhi = seg[i, ZHI]
        nx = seg[i, NX]
        ny = seg[i, NY]
        if dx * nx + dy * ny >= 0:
            nx, ny = -nx, -ny
            if scene.ints[i, CAPTEX] >= 0:
                _draw_cap(scene, k, px, py, dx, dy, rows, focal, rgb, depth, col, hits, filled)
        tex = scene.ints[i, TEX]
        u = seg[i, U0] + hits.along[k] * (seg[i, U1] - seg[i, U0])
        dv = (seg[i, V1] - seg[i, V0]) / (zhi - zlo)
        # One mip level and one light for the whole quad in this column.
        level = mip_level(
            scene, tex, footprint_texels(t, focal, seg[i, TPM], incidence(nx, ny, 0.0, dx, dy, 0.0))
        )
        light = brightness(scene, tex, nx, ny, 0.0, t)
        clipped = t if t < scene.max_depth else scene.max_depth
        # The rows whose ray is within [zlo, zhi] at depth t: slopes fall evenly from the top row down, so
        # they are a run of rows, found in closed form (one row of slack each side, checked below).
        r0 = 0
        r1 = 0
        if nrows > 1:
            r0 = max(int(math.floor(((zhi - cam_h) / t - rows[0]) / row_step)) - 1, 0)
            r1 = min(int(math.ceil(((zlo - cam_h) / t - rows[0]) / row_step)) + 1, nrows - 1)
        for r in range(r0, r1 + 1):
            if filled[r]:
                continue
            z = cam_h + t * rows[r]
            if z < zlo or z > zhi:
                continue
            filled[r] = True
            write_texel(scene, tex, level, u, seg[i, V0] + (z - zlo) * dv, light, rgb, r, col)
            depth[r, col] = clipped
    _draw_flats(scene, flat, px, py, dx, dy, rows, focal, rgb, depth, col, filled)


@numba.njit(cache=True)
def _draw_cap(scene, k, px, py, dx, dy, rows, focal, rgb, depth, col, hits, filled) -> None:
    """The cap of the obstacle whose far side is the column's ``k``-th hit, where the ray came down on it: a
    downward ray that was above the cap where it came in over the near side (the latest front hit of the same
    obstacle) and is below it here."""
    seg = scene.floats
    segi = scene.ints
    flats = scene.flats
    cam_h = scene.camera_height
    i = hits.segment[k]
    t = hits.t[k]
    cap_tex = segi[i, CAPTEX]
    cap_z = seg[i, CAPZ]
    t_in = 0.0
    for j in range(k - 1, -1, -1):
        o = hits.segment[j]
        if segi[o, GROUP] == segi[i, GROUP] and dx * seg[o, NX] + dy * seg[o, NY] < 0:
            t_in = hits.t[j]
            break
    for r in range(rows.shape[0]):
        yr = rows[r]
        if filled[r] or yr >= 0 or cam_h + t * yr > cap_z or cam_h + t_in * yr <= cap_z:
            continue
        filled[r] = True
        tc = (cam_h - cap_z) / (-yr)
        level = mip_level(
            scene, cap_tex, footprint_texels(tc, focal, flats[2, 3], incidence(0.0, 0.0, 1.0, dx, dy, yr))
        )
        light = brightness(scene, cap_tex, 0.0, 0.0, 1.0, tc)
        write_texel(
            scene,
            cap_tex,
            level,
            (px + tc * dx) * flats[2, 1],
            (py + tc * dy) * flats[2, 2],
            light,
            rgb,
            r,
            col,
        )
        depth[r, col] = tc if tc < scene.max_depth else scene.max_depth


@numba.njit(cache=True)
def _draw_flats(scene, flat, px, py, dx, dy, rows, focal, rgb, depth, col, filled) -> None:
    """The column's pixels left: the floor or the ceiling (the row's), or black at ``max_depth``."""
    flats = scene.flats
    max_depth = scene.max_depth
    for r in range(rows.shape[0]):
        if filled[r]:
            continue
        which = flat.which[r]
        if which < 0:
            for c in range(3):
                rgb[r, col, c] = 0
            depth[r, col] = max_depth
            continue
        t = flat.depth[r]
        yr = rows[r]
        tex = int(flats[which, 0])
        nz = 1.0 if which == 0 else -1.0
        level = mip_level(
            scene, tex, footprint_texels(t, focal, flats[which, 3], incidence(0.0, 0.0, nz, dx, dy, yr))
        )
        write_texel(
            scene,
            tex,
            level,
            (px + t * dx) * flats[which, 1],
            (py + t * dy) * flats[which, 2],
            flat.light[r],
            rgb,
            r,
            col,
        )
        depth[r, col] = t if t < max_depth else max_depth
