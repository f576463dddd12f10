"""The fast renderer's view of a 2.5-D scene from above: its vertical quads as segments of the floor plane,
a uniform grid listing the segments that cross each cell, and the walk of a 2-D ray through that grid.

A segment runs from (x0, y0) to (x1, y1) in the world frame and stands from ``zlo`` to ``zhi``; its front
(normal) is on the right of x0, y0 -> x1, y1. See :mod:`signnav.sim.render_fast`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from signnav.scenes.mesh import MeshPart
from signnav.sim.shading import TextureBank

# Columns of the segment table (float64).
X0, Y0, X1, Y1, ZLO, ZHI, U0, U1, V0, V1, NX, NY, TPM, CAPZ = range(14)
# Columns of the integer table: texture, full-height flag, cap texture (-1: no cap), obstacle (-1: none).
TEX, FULL, CAPTEX, GROUP = range(4)


class Segments(NamedTuple):
    """A scene's segments and the grid over them, passed to compiled code as one argument.

    Attributes:
        floats: (S, 14) float64 segment table, columns ``X0`` to ``CAPZ``: ends, height range, texture
            coordinates, normal, texels per metre, cap height (-1: no cap).
        ints: (S, 4) int64 segment table, columns ``TEX`` to ``GROUP``.
        origin_x, origin_y: world position of the grid's lower-left corner, metres.
        cell: the grid's cell size, metres.
        nx, ny: the grid's size in cells.
        cell_start: (nx * ny + 1,) int64: cell ``c`` (row-major, ``cy * nx + cx``) lists
            ``cell_items[cell_start[c]:cell_start[c + 1]]``.
        cell_items: int64 indices of the segments that cross each cell, cell after cell.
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


class RayHits(NamedTuple):
    """Room for the hits of one ray, nearest first: depth ``t``, position ``along`` the segment (0..1) and
    the ``segment`` hit, each (MAX_HITS,)."""

    t: np.ndarray
    along: np.ndarray
    segment: np.ndarray


def build_segments(parts: list[MeshPart], bank: TextureBank, wall_height: float, cell: float) -> Segments:
    """The segments of all parts' vertical quads (textures numbered as the parts) in a grid of ``cell`` m."""
    floats, ints = segment_table(parts, bank, wall_height)
    return Segments(floats, ints, *_grid(floats, float(cell)))


def segment_table(
    parts: list[MeshPart], bank: TextureBank, wall_height: float
) -> tuple[np.ndarray, np.ndarray]:
    """The vertical quads of all parts as segments: (S, 14) float64 and (S, 4) int64 tables."""
    floats, ints = [], []
    for tex, part in enumerate(parts):
        vertices, _, uv = part.quads
        if len(vertices) == 0:
            continue
        corners = vertices.reshape(-1, 4, 3)
        quv = uv.reshape(-1, 4, 2)
        p0, p1 = corners[:, 0, :2], corners[:, 1, :2]
        zlo, zhi = corners[:, 0, 2], corners[:, 3, 2]
        length = np.hypot(*(p1 - p0).T)
        keep = (length > 1e-9) & (zhi > zlo + 1e-9)
        p0, p1, zlo, zhi, length, quv = p0[keep], p1[keep], zlo[keep], zhi[keep], length[keep], quv[keep]
        group = part.groups[keep] if part.groups is not None else np.full(len(p0), -1)
        direction = (p1 - p0) / length[:, None]
        normal = np.column_stack([direction[:, 1], -direction[:, 0]])  # the right of p0 -> p1: the front
        u0, u1 = quv[:, 0, 0], quv[:, 1, 0]
        v0, v1 = quv[:, 0, 1], quv[:, 3, 1]
        # Texels per metre as the mesh renderer measures it: the square root of texel area over surface area.
        tpm = np.sqrt(
            np.abs(u1 - u0) * bank.widths[tex] / length * np.abs(v1 - v0) * bank.heights[tex] / (zhi - zlo)
        )
        full = (zlo <= 1e-6) & (zhi >= wall_height - 1e-6)
        has_cap = (part.name == "obstacles") & ~full & (zlo <= 1e-6)
        cap_z = np.where(has_cap, zhi, -1.0)
        floats.append(np.column_stack([p0, p1, zlo, zhi, u0, u1, v0, v1, normal, tpm, cap_z]))
        ints.append(np.column_stack([np.full(len(p0), tex), full, np.where(has_cap, tex, -1), group]))
    if not floats:
        return np.zeros((0, 14)), np.zeros((0, 4), dtype=np.int64)
    return np.ascontiguousarray(np.concatenate(floats)), np.ascontiguousarray(
        np.concatenate(ints).astype(np.int64)
    )


def _grid(segments: np.ndarray, cell: float) -> tuple[float, float, float, int, int, np.ndarray, np.ndarray]:
    """(origin_x, origin_y, cell, nx, ny, cell_start, cell_items) of a uniform grid listing, per cell, the
    segments that cross it (CSR arrays), with a free cell all round."""
    if len(segments) == 0:
        return 0.0, 0.0, cell, 1, 1, np.zeros(2, dtype=np.int64), np.zeros(0, dtype=np.int64)
    xs = np.concatenate([segments[:, X0], segments[:, X1]])
    ys = np.concatenate([segments[:, Y0], segments[:, Y1]])
    origin_x = float(xs.min()) - cell
    origin_y = float(ys.min()) - cell
    nx = int(math.ceil((xs.max() - origin_x) / cell)) + 2
    ny = int(math.ceil((ys.max() - origin_y) / cell)) + 2
    cells, owners = [], []
    for i, s in enumerate(segments):
        ids = _cells_crossed(s[X0], s[Y0], s[X1], s[Y1], origin_x, origin_y, cell, nx)
        cells.append(ids)
        owners.append(np.full(len(ids), i))
    cells_all = np.concatenate(cells)
    owners_all = np.concatenate(owners)
    order = np.argsort(cells_all, kind="stable")
    counts = np.bincount(cells_all, minlength=nx * ny)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return origin_x, origin_y, cell, nx, ny, start, owners_all[order].astype(np.int64)


def _cells_crossed(
    x0: float, y0: float, x1: float, y1: float, origin_x: float, origin_y: float, c: float, nx: int
) -> np.ndarray:
    """Every cell the segment touches (conservatively): cells of its bounding box not wholly on one side."""
    i0, i1 = int(math.floor((min(x0, x1) - origin_x) / c)), int(math.floor((max(x0, x1) - origin_x) / c))
    j0, j1 = int(math.floor((min(y0, y1) - origin_y) / c)), int(math.floor((max(y0, y1) - origin_y) / c))
    ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    eps = 1e-9 * c
    sides = []
    for ox, oy in ((0, 0), (1, 0), (0, 1), (1, 1)):
        cx = origin_x + (ii + ox) * c - x0
        cy = origin_y + (jj + oy) * c - y0
        sides.append((x1 - x0) * cy - (y1 - y0) * cx)
    sides = np.stack(sides)
    keep = ~((sides > eps).all(axis=0) | (sides < -eps).all(axis=0))
    return (jj[keep] * nx + ii[keep]).astype(np.int64)


@numba.njit(cache=True)
def trace_column(segments, ox, oy, dx, dy, hits, cam_h, y_top, y_bottom) -> int:
    """Hits of the ray (ox, oy) + t (dx, dy) with segments, nearest first, up to the first that hides all
    that lies beyond it in this column: a full-height wall, or a quad that covers every row (slopes y_bottom
    to y_top), as a sign does in a close-up.

    ``segments`` is a :class:`Segments` or any tuple with its fields. Fills ``hits`` (a :class:`RayHits`);
    returns how many.
    """
    seg = segments.floats
    gnx = segments.nx
    gny = segments.ny
    cell = segments.cell
    # Start in the grid (the camera is inside the scene; clamp just in case).
    cx = int(math.floor((ox - segments.origin_x) / cell))
    cy = int(math.floor((oy - segments.origin_y) / cell))
    if cx < 0 or cy < 0 or cx >= gnx or cy >= gny:
        return 0
    step_x = 1 if dx > 0 else -1
    step_y = 1 if dy > 0 else -1
    big = 1e30
    if abs(dx) > 1e-12:
        next_x = (segments.origin_x + (cx + (1 if dx > 0 else 0)) * cell - ox) / dx
        delta_x = cell / abs(dx)
    else:
        next_x = big
        delta_x = big
    if abs(dy) > 1e-12:
        next_y = (segments.origin_y + (cy + (1 if dy > 0 else 0)) * cell - oy) / dy
        delta_y = cell / abs(dy)
    else:
        next_y = big
        delta_y = big
    n = 0
    t_enter = 0.0
    while True:
        first = n
        t_exit = next_x if next_x < next_y else next_y
        c = cy * gnx + cx
        for k in range(segments.cell_start[c], segments.cell_start[c + 1]):
            n = _add_hit(seg, segments.cell_items[k], ox, oy, dx, dy, t_enter, t_exit, hits, n)
        # Only this cell's hits (and one before, for a tie at the cell edge) can block: an earlier one ended
        # the walk.
        for j in range(max(first - 1, 0), n):
            i = hits.segment[j]
            t = hits.t[j]
            if segments.ints[i, FULL] == 1 or (
                seg[i, ZLO] <= cam_h + t * y_bottom and cam_h + t * y_top <= seg[i, ZHI]
            ):
                return j + 1
        t_enter = t_exit
        if next_x < next_y:
            cx += step_x
            next_x += delta_x
        else:
            cy += step_y
            next_y += delta_y
        if cx < 0 or cy < 0 or cx >= gnx or cy >= gny:
            break
    return n


@numba.njit(cache=True, inline="always")
def _add_hit(seg, i, ox, oy, dx, dy, t_enter, t_exit, hits, n) -> int:
    """Insert the ray's hit with segment ``i``, if it is within the cell (t_enter to t_exit) and new, in
    depth order among the ``n`` hits so far (the farthest drops out when full); returns the new count."""
    ex = seg[i, X1] - seg[i, X0]
    ey = seg[i, Y1] - seg[i, Y0]
    den = dx * ey - dy * ex
    if abs(den) < 1e-12:
        return n
    wx = seg[i, X0] - ox
    wy = seg[i, Y0] - oy
    t = (wx * ey - wy * ex) / den
    if t <= 1e-6 or t < t_enter - 1e-9 or t > t_exit + 1e-9:
        return n
    s = (wx * dy - wy * dx) / den
    if s < 0.0 or s > 1.0:
        return n
    for j in range(n):
        if hits.segment[j] == i:
            return n
    if n < hits.t.shape[0]:
        n += 1
    j = n - 1
    while j > 0 and hits.t[j - 1] > t:
        hits.t[j] = hits.t[j - 1]
        hits.along[j] = hits.along[j - 1]
        hits.segment[j] = hits.segment[j - 1]
        j -= 1
    hits.t[j] = t
    hits.along[j] = s
    hits.segment[j] = i
    return n
