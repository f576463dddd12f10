"""Reading a sign's arrow class from the hint crop, by matching its glyph against drawn templates, and the
turn each arrow class stands for."""

from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np

from signnav.scenes.semantics import ARROW_CLASSES
from signnav.scenes.textures import arrow_glyph

# The turn (degrees, counter-clockwise) that each arrow class stands for, relative to the approach heading.
ARROW_TURN_DEG = {
    "straight": 0.0,
    "straight_left": 45.0,
    "left": 90.0,
    "straight_right": -45.0,
    "right": -90.0,
    "back": 180.0,
}
TEMPLATE_CELLS = 16  # crops and templates are compared at 16 x 16 cells
TEMPLATE_SHIFTS = (-2, -1, 0, 1, 2)  # cells a template may be shifted by in x and y
TEMPLATE_SCALES = (0.9, 1.0, 1.1)
TEMPLATE_SHEARS = (-0.35, 0.0, 0.35)  # vertical shear of a glyph seen from the side


def glyph_mask(crop: np.ndarray) -> np.ndarray:
    """(h, w) float mask of the white glyph in a hint crop: bright and grey pixels within the rows and columns
    that the green board spans (a wall or floor beside the board is grey too)."""
    crop = np.asarray(crop, dtype=np.float32)
    red, green = crop[..., 0], crop[..., 1]
    board = green > red + 25.0  # the board's red is 0 in any light; the glyph's is as bright as its green
    rows, cols = board.mean(axis=1) > 0.1, board.mean(axis=0) > 0.1
    if not rows.any() or not cols.any():
        return np.zeros(red.shape, dtype=np.float32)
    r0, r1 = np.flatnonzero(rows)[[0, -1]]
    c0, c1 = np.flatnonzero(cols)[[0, -1]]
    inside = np.zeros(red.shape, dtype=bool)
    inside[r0 : r1 + 1, c0 : c1 + 1] = True
    top = float(red[inside].max())
    if top < 30.0:
        return np.zeros(red.shape, dtype=np.float32)
    return ((red > 0.5 * top) & inside & ~board).astype(np.float32)


def _cells(mask: np.ndarray) -> np.ndarray:
    """A mask averaged down to TEMPLATE_CELLS x TEMPLATE_CELLS."""
    size = mask.shape[0] - mask.shape[0] % TEMPLATE_CELLS
    k = size // TEMPLATE_CELLS
    return mask[:size, :size].reshape(TEMPLATE_CELLS, k, TEMPLATE_CELLS, k).mean(axis=(1, 3))


@lru_cache(maxsize=8)
def _templates(crop_margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(labels (K,), unit-norm zero-mean templates (K, cells * cells)) of every arrow class, shift and scale,
    drawn where a hint crop with ``crop_margin`` shows its glyph."""
    supersample, hi = 4, 256
    n = TEMPLATE_CELLS * supersample
    labels, rows = [], []
    for arrow in ARROW_CLASSES:
        glyph = arrow_glyph(arrow, hi)[..., 0] > 127
        for scale, shear, dy, dx in itertools.product(
            TEMPLATE_SCALES, TEMPLATE_SHEARS, TEMPLATE_SHIFTS, TEMPLATE_SHIFTS
        ):
            centres = (np.arange(n) + 0.5) / n - 0.5  # crop coordinates, from the crop's centre
            cx, cy = np.meshgrid(centres - dx / TEMPLATE_CELLS, centres - dy / TEMPLATE_CELLS)
            cy = cy - shear * cx  # a face seen obliquely: its vertical edges shortened towards the far side
            gx = cx * (1 + 2 * crop_margin) / scale + 0.5
            gy = cy * (1 + 2 * crop_margin) / scale + 0.5
            ix, iy = np.floor(gx * hi).astype(int), np.floor(gy * hi).astype(int)
            inside = (ix >= 0) & (ix < hi) & (iy >= 0) & (iy < hi)
            image = np.zeros((n, n), dtype=np.float32)
            image[inside] = glyph[iy[inside], ix[inside]]
            cells = _cells(image).ravel()
            cells = cells - cells.mean()
            rows.append(cells / max(float(np.linalg.norm(cells)), 1e-6))
            labels.append(arrow)
    return np.array(labels), np.array(rows, dtype=np.float32)


def read_arrow(crop: np.ndarray, crop_margin: float = 0.1) -> tuple[str | None, float]:
    """(arrow class, match score in [-1, 1]) of a hint crop, by its best-matching glyph template; (None, 0)
    for a blank crop. ``crop_margin``: the fraction of the glyph's size that the crop shows beyond each
    side."""
    mask = glyph_mask(crop)
    if mask.sum() < 0.02 * mask.size:
        return None, 0.0
    size = mask.shape[0] - mask.shape[0] % TEMPLATE_CELLS
    if size < TEMPLATE_CELLS:
        return None, 0.0
    cells = _cells(mask[:size, :size]).ravel()
    cells = cells - cells.mean()
    norm = float(np.linalg.norm(cells))
    if norm < 1e-6:
        return None, 0.0
    labels, templates = _templates(float(crop_margin))
    scores = templates @ (cells / norm)
    best = int(np.argmax(scores))
    return str(labels[best]), float(scores[best])
