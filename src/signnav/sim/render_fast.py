"""The fast renderer for 2.5-D scenes: one 2-D ray per image column, floor and ceiling in closed form.

Every procedural and imported scene is 2.5-D: vertical quads (walls, door jambs, obstacle sides, door leaves,
sign faces and backs) standing on a flat floor under a flat ceiling, with obstacles capped at their heights.
Seen from above each quad is a segment with a height range. For each image column the renderer walks a
uniform grid of segments along the column's ray (in the floor plane) and collects the quads it crosses,
nearest first, until a wall that spans floor to ceiling. A pixel of that column takes the first quad whose
height range holds the pixel's ray at the quad's depth; an obstacle's far side, crossed below its height,
means the ray came down on its cap; the pixels left see the floor or the ceiling, at depths solved in closed
form. Texturing and light are :mod:`signnav.sim.shading`'s, from the same parts as the mesh
(:func:`signnav.scenes.mesh.scene_parts`), so this renderer and :mod:`signnav.sim.render_mesh` give the
same picture.

:meth:`FastRenderer.render_batch` renders many poses in one call over all of numba's threads.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from signnav.scenes.mesh import MeshPart, scene_parts
from signnav.scenes.semantics import Scene
from signnav.scenes.textures import material_tile_m
from signnav.sim.camera import CameraConfig
from signnav.sim.renderer import RENDER_SIGN_PX_PER_M
from signnav.sim.shading import (
    SIGN_MIN_BRIGHTNESS,
    TextureBank,
    brightness,
    footprint_texels,
    incidence,
    mip_level,
    write_texel,
)

CELL_SIZE_M = 1.0
MAX_HITS = 48

# Columns of the segment table (float64).
_X0, _Y0, _X1, _Y1, _ZLO, _ZHI, _U0, _U1, _V0, _V1, _NX, _NY, _TPM, _CAPZ = range(14)
# Columns of the integer table: texture, full-height flag, cap texture (-1: no cap), obstacle (-1: none).
_TEX, _FULL, _CAPTEX, _GROUP = range(4)


class FastRenderer:
    """RGB-D images of a 2.5-D scene from any pose, one 2-D ray per column.

    Args:
        scene: the scene (its floor plan and signs).
        camera: image size, field of view, camera height, depth clip.
        labels: draw place names on the signs, as the dataset's scenes were made.
        sign_px_per_m: resolution of the sign textures (sharper than the GLB's, for the hint crop).
    """

    def __init__(
        self,
        scene: Scene,
        camera: CameraConfig | None = None,
        labels: bool = False,
        sign_px_per_m: float = RENDER_SIGN_PX_PER_M,
    ) -> None:
        self.camera = camera or CameraConfig()
        self.scene = scene
        plan = scene.plan
        self.wall_height = float(plan.wall_height)
        parts = scene_parts(scene, labels=labels, sign_px_per_m=sign_px_per_m)
        self.bank = TextureBank(
            [p.image for p in parts], [SIGN_MIN_BRIGHTNESS if p.name == "signs" else 0.0 for p in parts]
        )
        tex_of = {p.name: i for i, p in enumerate(parts)}
        self.segments, self.segment_ints = _segment_table(parts, self.bank, self.wall_height)
        self.flats = _flat_table(parts, tex_of, self.bank, plan.style)
        self.grid = _SegmentGrid(self.segments, CELL_SIZE_M)
        self._default_slopes: tuple[np.ndarray, np.ndarray, float] | None = None

    @property
    def segment_count(self) -> int:
        return len(self.segments)

    def render(
        self,
        pose: np.ndarray,
        window: tuple[float, float, float, float] | None = None,
        size: tuple[int, int] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and depth (H, W) float32 (metres along the optical axis, clipped) from ``pose``.

        Args:
            pose: (x, y, heading) of the agent; the camera stands ``camera.height_m`` above (x, y).
            window: (x0, y0, x1, y1) in the image's pixels: render only that part of the view...
            size: ...at this (width, height), as a crop of a sharper frame.
        """
        cols, rows, focal = self._slopes(window, size)
        rgb = np.empty((len(rows), len(cols), 3), dtype=np.uint8)
        depth = np.empty((len(rows), len(cols)), dtype=np.float32)
        pose = np.asarray(pose, dtype=np.float64)
        _render_one(*self._args(), pose[0], pose[1], pose[2], cols, rows, focal, rgb, depth)
        return rgb, depth

    def render_batch(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """RGB (B, H, W, 3) and depth (B, H, W) for poses (B, 3), over all of numba's threads."""
        poses = np.ascontiguousarray(np.asarray(poses, dtype=np.float64).reshape(-1, 3))
        cols, rows, focal = self._slopes(None, None)
        rgb = np.empty((len(poses), len(rows), len(cols), 3), dtype=np.uint8)
        depth = np.empty((len(poses), len(rows), len(cols)), dtype=np.float32)
        _render_batch(*self._args(), poses, cols, rows, focal, rgb, depth)
        return rgb, depth

    def _slopes(self, window, size) -> tuple[np.ndarray, np.ndarray, float]:
        if window is not None:
            return self.camera.window_slopes(window, size)
        if self._default_slopes is None:
            self._default_slopes = self.camera.window_slopes()
        return self._default_slopes

    def _args(self) -> tuple:
        g = self.grid
        return (
            self.segments,
            self.segment_ints,
            g.origin_x,
            g.origin_y,
            g.cell,
            g.nx,
            g.ny,
            g.start,
            g.items,
            self.flats,
            *self.bank.arrays(),
            self.camera.height_m,
            self.wall_height,
            self.camera.max_depth,
        )


def _segment_table(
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


def _flat_table(parts: list[MeshPart], tex_of: dict[str, int], bank: TextureBank, style) -> np.ndarray:
    """Rows (texture, 1 / tile width, 1 / tile height, texels per metre) for floor, ceiling, obstacle caps."""
    table = np.full((3, 4), -1.0)
    for row, (part, material) in enumerate(
        (("floor", "floor"), ("ceiling", "ceiling"), ("obstacles", "obstacle"))
    ):
        if part not in tex_of:
            continue
        tex = tex_of[part]
        tile_w, tile_h = material_tile_m(material, style)
        table[row] = (
            tex,
            1.0 / tile_w,
            1.0 / tile_h,
            math.sqrt(bank.widths[tex] / tile_w * bank.heights[tex] / tile_h),
        )
    return table


class _SegmentGrid:
    """A uniform grid over the floor plane listing, per cell, the segments that cross it (CSR arrays)."""

    def __init__(self, segments: np.ndarray, cell: float) -> None:
        self.cell = float(cell)
        if len(segments) == 0:
            self.origin_x = self.origin_y = 0.0
            self.nx = self.ny = 1
            self.start = np.zeros(2, dtype=np.int64)
            self.items = np.zeros(0, dtype=np.int64)
            return
        xs = np.concatenate([segments[:, _X0], segments[:, _X1]])
        ys = np.concatenate([segments[:, _Y0], segments[:, _Y1]])
        self.origin_x = float(xs.min()) - cell
        self.origin_y = float(ys.min()) - cell
        self.nx = int(math.ceil((xs.max() - self.origin_x) / cell)) + 2
        self.ny = int(math.ceil((ys.max() - self.origin_y) / cell)) + 2
        cells, owners = [], []
        for i, s in enumerate(segments):
            ids = self._cells_crossed(s[_X0], s[_Y0], s[_X1], s[_Y1])
            cells.append(ids)
            owners.append(np.full(len(ids), i))
        cells_all = np.concatenate(cells)
        owners_all = np.concatenate(owners)
        order = np.argsort(cells_all, kind="stable")
        counts = np.bincount(cells_all, minlength=self.nx * self.ny)
        self.start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.items = owners_all[order].astype(np.int64)

    def _cells_crossed(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        """Every cell the segment touches (conservatively): cells of its bounding box not wholly on one side."""
        c = self.cell
        i0, i1 = (
            int(math.floor((min(x0, x1) - self.origin_x) / c)),
            int(math.floor((max(x0, x1) - self.origin_x) / c)),
        )
        j0, j1 = (
            int(math.floor((min(y0, y1) - self.origin_y) / c)),
            int(math.floor((max(y0, y1) - self.origin_y) / c)),
        )
        ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
        ii, jj = ii.ravel(), jj.ravel()
        eps = 1e-9 * c
        sides = []
        for ox, oy in ((0, 0), (1, 0), (0, 1), (1, 1)):
            cx = self.origin_x + (ii + ox) * c - x0
            cy = self.origin_y + (jj + oy) * c - y0
            sides.append((x1 - x0) * cy - (y1 - y0) * cx)
        sides = np.stack(sides)
        keep = ~((sides > eps).all(axis=0) | (sides < -eps).all(axis=0))
        return (jj[keep] * self.nx + ii[keep]).astype(np.int64)


@numba.njit(cache=True)
def _trace_column(
    seg,
    segi,
    gox,
    goy,
    cell,
    gnx,
    gny,
    gstart,
    gitems,
    ox,
    oy,
    dx,
    dy,
    hit_t,
    hit_s,
    hit_id,
    cam_h,
    y_top,
    y_bottom,
) -> int:
    """Hits of the ray (ox, oy) + t (dx, dy) with segments, nearest first, up to the first that hides all
    that lies beyond it in this column: a full-height wall, or a quad that covers every row (slopes y_bottom
    to y_top), as a sign does in a close-up.

    Fills hit_t, hit_s (position along the segment, 0..1) and hit_id; returns how many.
    """
    n = 0
    # Start in the grid (the camera is inside the scene; clamp just in case).
    fx = (ox - gox) / cell
    fy = (oy - goy) / cell
    cx = int(math.floor(fx))
    cy = int(math.floor(fy))
    if cx < 0 or cy < 0 or cx >= gnx or cy >= gny:
        return 0
    step_x = 1 if dx > 0 else -1
    step_y = 1 if dy > 0 else -1
    big = 1e30
    if abs(dx) > 1e-12:
        next_x = (gox + (cx + (1 if dx > 0 else 0)) * cell - ox) / dx
        delta_x = cell / abs(dx)
    else:
        next_x = big
        delta_x = big
    if abs(dy) > 1e-12:
        next_y = (goy + (cy + (1 if dy > 0 else 0)) * cell - oy) / dy
        delta_y = cell / abs(dy)
    else:
        next_y = big
        delta_y = big
    t_enter = 0.0
    while True:
        first = n
        t_exit = next_x if next_x < next_y else next_y
        c = cy * gnx + cx
        for k in range(gstart[c], gstart[c + 1]):
            i = gitems[k]
            ex = seg[i, _X1] - seg[i, _X0]
            ey = seg[i, _Y1] - seg[i, _Y0]
            den = dx * ey - dy * ex
            if abs(den) < 1e-12:
                continue
            wx = seg[i, _X0] - ox
            wy = seg[i, _Y0] - oy
            t = (wx * ey - wy * ex) / den
            if t <= 1e-6 or t < t_enter - 1e-9 or t > t_exit + 1e-9:
                continue
            s = (wx * dy - wy * dx) / den
            if s < 0.0 or s > 1.0:
                continue
            seen = False
            for j in range(n):
                if hit_id[j] == i:
                    seen = True
                    break
            if seen:
                continue
            # Insert in depth order.
            if n < hit_t.shape[0]:
                n += 1
            j = n - 1
            while j > 0 and hit_t[j - 1] > t:
                hit_t[j] = hit_t[j - 1]
                hit_s[j] = hit_s[j - 1]
                hit_id[j] = hit_id[j - 1]
                j -= 1
            hit_t[j] = t
            hit_s[j] = s
            hit_id[j] = i
        # Only this cell's hits (and one before, for a tie at the cell edge) can block: an earlier one ended the walk.
        for j in range(max(first - 1, 0), n):
            i = hit_id[j]
            t = hit_t[j]
            if segi[i, _FULL] == 1 or (
                seg[i, _ZLO] <= cam_h + t * y_bottom and cam_h + t * y_top <= seg[i, _ZHI]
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


@numba.njit(cache=True)
def _flat_rows(rows, flats, min_brightness, cam_h, ceiling_h):
    """Per image row: which flat surface it sees past every quad (0 floor, 1 ceiling, -1 none), at what
    depth, and in what light; the same for every column."""
    n = rows.shape[0]
    which = np.full(n, -1, dtype=np.int64)
    depth = np.zeros(n)
    light = np.zeros(n)
    for r in range(n):
        yr = rows[r]
        if yr < 0 and flats[0, 0] >= 0:
            which[r] = 0
            depth[r] = cam_h / (-yr)
            light[r] = brightness(min_brightness, int(flats[0, 0]), 0.0, 0.0, 1.0, depth[r])
        elif yr > 0 and flats[1, 0] >= 0:
            which[r] = 1
            depth[r] = (ceiling_h - cam_h) / yr
            light[r] = brightness(min_brightness, int(flats[1, 0]), 0.0, 0.0, -1.0, depth[r])
    return which, depth, light


@numba.njit(cache=True)
def _render_column(
    seg,
    segi,
    gox,
    goy,
    cell,
    gnx,
    gny,
    gstart,
    gitems,
    flats,
    texels,
    offset,
    level_width,
    level_height,
    levels,
    min_brightness,
    cam_h,
    max_depth,
    flat_which,
    flat_depth,
    flat_light,
    px,
    py,
    heading,
    xc,
    rows,
    focal,
    rgb,
    depth,
    col,
    hit_t,
    hit_s,
    hit_id,
    filled,
) -> None:
    dx = math.cos(heading) + xc * math.sin(heading)
    dy = math.sin(heading) - xc * math.cos(heading)
    nrows = rows.shape[0]
    n = _trace_column(
        seg,
        segi,
        gox,
        goy,
        cell,
        gnx,
        gny,
        gstart,
        gitems,
        px,
        py,
        dx,
        dy,
        hit_t,
        hit_s,
        hit_id,
        cam_h,
        rows[0],
        rows[nrows - 1],
    )
    row_step = (rows[nrows - 1] - rows[0]) / (nrows - 1) if nrows > 1 else -1.0
    for r in range(nrows):
        filled[r] = False
    for k in range(n):
        i = hit_id[k]
        t = hit_t[k]
        zlo = seg[i, _ZLO]
        zhi = seg[i, _ZHI]
        nx = seg[i, _NX]
        ny = seg[i, _NY]
        front = dx * nx + dy * ny < 0
        if not front:
            nx, ny = -nx, -ny
        cap_tex = segi[i, _CAPTEX]
        tex = segi[i, _TEX]
        u = seg[i, _U0] + hit_s[k] * (seg[i, _U1] - seg[i, _U0])
        dv = (seg[i, _V1] - seg[i, _V0]) / (zhi - zlo)
        # One mip level and one light for the whole quad in this column.
        level = mip_level(
            levels, tex, footprint_texels(t, focal, seg[i, _TPM], incidence(nx, ny, 0.0, dx, dy, 0.0))
        )
        light = brightness(min_brightness, tex, nx, ny, 0.0, t)
        clipped = t if t < max_depth else max_depth
        capped = not front and cap_tex >= 0
        if capped:
            # The far side of a capped obstacle: a downward ray that was above the cap where it came in over
            # the near side (the latest front hit of the same obstacle) and is below it here came down on it.
            cap_z = seg[i, _CAPZ]
            t_in = 0.0
            for j in range(k - 1, -1, -1):
                o = hit_id[j]
                if segi[o, _GROUP] == segi[i, _GROUP] and dx * seg[o, _NX] + dy * seg[o, _NY] < 0:
                    t_in = hit_t[j]
                    break
            for r in range(nrows):
                yr = rows[r]
                if filled[r] or yr >= 0 or cam_h + t * yr > cap_z or cam_h + t_in * yr <= cap_z:
                    continue
                filled[r] = True
                tc = (cam_h - cap_z) / (-yr)
                cl = mip_level(
                    levels,
                    cap_tex,
                    footprint_texels(tc, focal, flats[2, 3], incidence(0.0, 0.0, 1.0, dx, dy, yr)),
                )
                clight = brightness(min_brightness, cap_tex, 0.0, 0.0, 1.0, tc)
                write_texel(
                    texels,
                    offset,
                    level_width,
                    level_height,
                    cap_tex,
                    cl,
                    (px + tc * dx) * flats[2, 1],
                    (py + tc * dy) * flats[2, 2],
                    clight,
                    rgb,
                    r,
                    col,
                )
                depth[r, col] = tc if tc < max_depth else max_depth
        # The rows whose ray is within [zlo, zhi] at depth t: slopes fall evenly from the top row down, so
        # they are a run of rows, found in closed form (one row of slack each side, checked below).
        if nrows > 1:
            r0 = int(math.floor(((zhi - cam_h) / t - rows[0]) / row_step)) - 1
            r1 = int(math.ceil(((zlo - cam_h) / t - rows[0]) / row_step)) + 1
            r0 = 0 if r0 < 0 else r0
            r1 = nrows - 1 if r1 > nrows - 1 else r1
        else:
            r0 = 0
            r1 = 0
        for r in range(r0, r1 + 1):
            if filled[r]:
                continue
            yr = rows[r]
            z = cam_h + t * yr
            if z < zlo or z > zhi:
                continue
            filled[r] = True
            write_texel(
                texels,
                offset,
                level_width,
                level_height,
                tex,
                level,
                u,
                seg[i, _V0] + (z - zlo) * dv,
                light,
                rgb,
                r,
                col,
            )
            depth[r, col] = clipped
    for r in range(nrows):
        if filled[r]:
            continue
        which = flat_which[r]
        if which < 0:
            for c in range(3):
                rgb[r, col, c] = 0
            depth[r, col] = max_depth
            continue
        t = flat_depth[r]
        yr = rows[r]
        tex = int(flats[which, 0])
        nz = 1.0 if which == 0 else -1.0
        level = mip_level(
            levels, tex, footprint_texels(t, focal, flats[which, 3], incidence(0.0, 0.0, nz, dx, dy, yr))
        )
        write_texel(
            texels,
            offset,
            level_width,
            level_height,
            tex,
            level,
            (px + t * dx) * flats[which, 1],
            (py + t * dy) * flats[which, 2],
            flat_light[r],
            rgb,
            r,
            col,
        )
        depth[r, col] = t if t < max_depth else max_depth


@numba.njit(cache=True)
def _render_one(
    seg,
    segi,
    gox,
    goy,
    cell,
    gnx,
    gny,
    gstart,
    gitems,
    flats,
    texels,
    offset,
    level_width,
    level_height,
    levels,
    min_brightness,
    cam_h,
    ceiling_h,
    max_depth,
    px,
    py,
    heading,
    cols,
    rows,
    focal,
    rgb,
    depth,
) -> None:
    hit_t = np.empty(MAX_HITS)
    hit_s = np.empty(MAX_HITS)
    hit_id = np.empty(MAX_HITS, dtype=np.int64)
    filled = np.empty(rows.shape[0], dtype=np.bool_)
    which, flat_depth, flat_light = _flat_rows(rows, flats, min_brightness, cam_h, ceiling_h)
    for col in range(cols.shape[0]):
        _render_column(
            seg,
            segi,
            gox,
            goy,
            cell,
            gnx,
            gny,
            gstart,
            gitems,
            flats,
            texels,
            offset,
            level_width,
            level_height,
            levels,
            min_brightness,
            cam_h,
            max_depth,
            which,
            flat_depth,
            flat_light,
            px,
            py,
            heading,
            cols[col],
            rows,
            focal,
            rgb,
            depth,
            col,
            hit_t,
            hit_s,
            hit_id,
            filled,
        )


@numba.njit(cache=True, parallel=True)
def _render_batch(
    seg,
    segi,
    gox,
    goy,
    cell,
    gnx,
    gny,
    gstart,
    gitems,
    flats,
    texels,
    offset,
    level_width,
    level_height,
    levels,
    min_brightness,
    cam_h,
    ceiling_h,
    max_depth,
    poses,
    cols,
    rows,
    focal,
    rgb,
    depth,
) -> None:
    count = poses.shape[0]
    width = cols.shape[0]
    chunk = 16
    chunks_per_frame = (width + chunk - 1) // chunk
    which, flat_depth, flat_light = _flat_rows(rows, flats, min_brightness, cam_h, ceiling_h)
    for job in numba.prange(count * chunks_per_frame):
        b = job // chunks_per_frame
        c0 = (job % chunks_per_frame) * chunk
        c1 = min(width, c0 + chunk)
        hit_t = np.empty(MAX_HITS)
        hit_s = np.empty(MAX_HITS)
        hit_id = np.empty(MAX_HITS, dtype=np.int64)
        filled = np.empty(rows.shape[0], dtype=np.bool_)
        for col in range(c0, c1):
            _render_column(
                seg,
                segi,
                gox,
                goy,
                cell,
                gnx,
                gny,
                gstart,
                gitems,
                flats,
                texels,
                offset,
                level_width,
                level_height,
                levels,
                min_brightness,
                cam_h,
                max_depth,
                which,
                flat_depth,
                flat_light,
                poses[b, 0],
                poses[b, 1],
                poses[b, 2],
                cols[col],
                rows,
                focal,
                rgb[b],
                depth[b],
                col,
                hit_t,
                hit_s,
                hit_id,
                filled,
            )
