"""The compiled test of which glyph is the hint: in view, turned to the camera, near and tall enough, not
hidden (the rules are :mod:`signnav.sim.hints`'s); one call checks every row that serves a destination."""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True, inline="always")
def _project(px, py, fx, fy, rx, ry, cam_h, width, height, focal, x, y, z):
    """(u, v, depth) of a world point in the image of a camera at (px, py) looking along (fx, fy)."""
    dx = x - px
    dy = y - py
    d = dx * fx + dy * fy
    safe = d if abs(d) > 1e-9 else 1e-9
    u = width / 2.0 + focal * (dx * rx + dy * ry) / safe
    v = height / 2.0 - focal * (z - cam_h) / safe
    return u, v, d


@numba.njit(cache=True)
def best_visible(
    corners,
    centres,
    normals,
    samples,
    px,
    py,
    heading,
    cam_h,
    width,
    height,
    focal,
    max_depth,
    reading_distance,
    cos_max_angle,
    min_pixels,
    depth,
    box,
) -> int:
    """Index of the visible glyph that looks tallest (its box into ``box``), or -1. See
    :mod:`signnav.sim.hints` for the rules."""
    fx = math.cos(heading)
    fy = math.sin(heading)
    rx = math.sin(heading)
    ry = -math.cos(heading)
    best = -1
    best_tall = -1.0
    for k in range(corners.shape[0]):
        ex = px - centres[k, 0]
        ey = py - centres[k, 1]
        ez = cam_h - centres[k, 2]
        flat = math.sqrt(ex * ex + ey * ey)
        if flat < 1e-6 or math.sqrt(flat * flat + ez * ez) > reading_distance:
            continue
        if ex * normals[k, 0] + ey * normals[k, 1] < cos_max_angle * flat:
            continue
        cu, cv, cd = _project(
            px, py, fx, fy, rx, ry, cam_h, width, height, focal, centres[k, 0], centres[k, 1], centres[k, 2]
        )
        if cd <= 0.05 or cu < 0 or cu >= width or cv < 0 or cv >= height:
            continue
        umin = 1e30
        umax = -1e30
        vmin = 1e30
        vmax = -1e30
        behind = False
        for j in range(4):
            u, v, d = _project(
                px,
                py,
                fx,
                fy,
                rx,
                ry,
                cam_h,
                width,
                height,
                focal,
                corners[k, j, 0],
                corners[k, j, 1],
                corners[k, j, 2],
            )
            if d <= 0.05:
                behind = True
            umin = min(umin, u)
            umax = max(umax, u)
            vmin = min(vmin, v)
            vmax = max(vmax, v)
        tall = vmax - vmin
        if behind or tall < min_pixels or tall <= best_tall:
            continue
        # Occlusion: most of five points across the glyph, its centre among them, must be what depth sees.
        inside = 0
        seen = 0
        centre_seen = False
        for j in range(samples.shape[1]):
            u, v, d = _project(
                px,
                py,
                fx,
                fy,
                rx,
                ry,
                cam_h,
                width,
                height,
                focal,
                samples[k, j, 0],
                samples[k, j, 1],
                samples[k, j, 2],
            )
            if d <= 0.05 or u < 0 or u >= width or v < 0 or v >= height:
                continue
            inside += 1
            expected = min(d, max_depth)
            if depth[int(v), int(u)] >= expected - max(0.05, 0.02 * expected):
                seen += 1
                if j == 0:
                    centre_seen = True
        if not centre_seen or 2 * seen <= inside:
            continue
        best = k
        best_tall = tall
        box[0] = umin
        box[1] = vmin
        box[2] = umax
        box[3] = vmax
    return best
