"""Rooms, halls, corridors and destinations found in a free-space mask, in pixel coordinates.

Everything here works on a (H, W) bool mask of free pixels (row 0 at the top) and its clearance field; the
caller turns pixels into world coordinates. Used by :mod:`signnav.scenes.mapimport`.

Segmentation: a watershed of the clearance field (distance to the nearest wall) from its maxima splits the
free space at its narrow passages. Two neighbouring basins are one space when the clearance at the passage
between them is at least ``MERGE_RATIO`` of the larger basin's peak (a corridor cut by noise into pieces, a room
cut by a desk), and tiny basins join their widest neighbour. A door, a fraction of both rooms' widths, keeps
them apart. Each segment is then a hall (wide and large), a corridor (long and narrow) or a room.

Places: one at the clearance maximum of each sizeable room and hall, and one at each dead end (the tip of a
long skeleton branch of a corridor), kept greedily (halls, then rooms by area, then dead ends) at least
``spacing_m`` apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import skfmm
from scipy import ndimage
from skimage.feature import peak_local_max
from skimage.morphology import h_maxima, skeletonize
from skimage.segmentation import watershed

MERGE_RATIO = 0.6
MIN_SEGMENT_M2 = 3.0
MIN_ROOM_M2 = 5.0
HALL_CLEARANCE_M = 2.0
HALL_MIN_M2 = 40.0
CORRIDOR_MAX_WIDTH_M = 3.0
CORRIDOR_ELONGATION = 3.0
MIN_DEAD_END_BRANCH_M = 3.0
PEAK_DYNAMIC_M = 0.1
KIND_ORDER = {"hall": 0, "dead_end": 1, "room": 2, "hall_centre": 3}
M2_PER_PLACE = 70.0
MIN_PLACES = 8
CATEGORY_TITLES = {"hall": "Hall", "room": "Room", "dead_end": "Dead end"}


@dataclass(frozen=True)
class Segment:
    """A part of the free space between narrow passages.

    Attributes:
        label: its value in the label image (1, 2, ...).
        kind: "room", "hall" or "corridor".
        area_m2: floor area.
        peak_rc: (row, col) of its clearance maximum.
        peak_clearance: clearance at that pixel, metres.
    """

    label: int
    kind: str
    area_m2: float
    peak_rc: tuple[int, int]
    peak_clearance: float


def clearance_field(free: np.ndarray, resolution: float) -> np.ndarray:
    """(H, W) distance in metres from each free pixel's centre to the nearest non-free pixel's edge; 0 outside."""
    distance_px = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1]
    return np.where(free, (distance_px - 0.5) * resolution, 0.0)


def segment_free_space(
    free: np.ndarray, clearance: np.ndarray, resolution: float
) -> tuple[np.ndarray, list[Segment]]:
    """Split the free space at narrow passages. Returns the (H, W) int label image (0 outside) and segments."""
    if not free.any():
        return np.zeros(free.shape, dtype=np.int32), []
    # Whole centimetres make the maxima of a plateau one marker instead of many float near-ties.
    clearance_cm = np.round(clearance * 100.0).astype(np.int32)
    peaks = h_maxima(clearance_cm, max(1, round(PEAK_DYNAMIC_M * 100.0))).astype(bool) & free
    markers, _ = ndimage.label(peaks, structure=np.ones((3, 3), dtype=bool))
    basins = watershed(-clearance_cm, markers, mask=free)
    labels = _merge_basins(basins, clearance, resolution)
    return labels, _describe_segments(labels, clearance, resolution)


def _merge_basins(basins: np.ndarray, clearance: np.ndarray, resolution: float) -> np.ndarray:
    count = int(basins.max())
    index = np.arange(1, count + 1)
    peak = np.concatenate([[0.0], ndimage.maximum(clearance, basins, index)])
    area = np.bincount(basins.ravel(), minlength=count + 1).astype(np.float64) * resolution**2
    pairs = _passages(basins, clearance)
    parent = np.arange(count + 1)

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = int(parent[k])
        return k

    def join(a: int, b: int) -> None:
        parent[b] = a
        peak[a], area[a] = max(peak[a], peak[b]), area[a] + area[b]

    for a, b, saddle in pairs:  # widest passages first
        ra, rb = root(a), root(b)
        if ra != rb and saddle >= MERGE_RATIO * max(peak[ra], peak[rb]):
            join(ra, rb)
    for a, b, _ in pairs:
        ra, rb = root(a), root(b)
        if ra != rb and min(area[ra], area[rb]) < MIN_SEGMENT_M2:
            join(ra, rb) if area[ra] >= area[rb] else join(rb, ra)
    roots = np.array([root(k) for k in range(count + 1)])
    _, compact = np.unique(roots, return_inverse=True)  # root 0 (outside) stays 0: it is the smallest
    return compact[basins].astype(np.int32)


def _passages(labels: np.ndarray, clearance: np.ndarray) -> list[tuple[int, int, float]]:
    """(a, b, saddle) for each pair of touching labels, saddle the widest clearance along their border, sorted
    widest first."""
    found: dict[tuple[int, int], float] = {}
    for axis in (0, 1):
        a = labels.take(range(labels.shape[axis] - 1), axis=axis).ravel()
        b = labels.take(range(1, labels.shape[axis]), axis=axis).ravel()
        ca = clearance.take(range(labels.shape[axis] - 1), axis=axis).ravel()
        cb = clearance.take(range(1, labels.shape[axis]), axis=axis).ravel()
        border = (a != b) & (a > 0) & (b > 0)
        lo, hi = np.minimum(a[border], b[border]), np.maximum(a[border], b[border])
        saddle = np.minimum(ca[border], cb[border])
        for key, value in zip(zip(lo.tolist(), hi.tolist(), strict=True), saddle.tolist(), strict=True):
            if value > found.get(key, -1.0):
                found[key] = value
    return sorted(((a, b, s) for (a, b), s in found.items()), key=lambda t: (-t[2], t[0], t[1]))


def _describe_segments(labels: np.ndarray, clearance: np.ndarray, resolution: float) -> list[Segment]:
    count = int(labels.max())
    index = np.arange(1, count + 1)
    areas = np.bincount(labels.ravel(), minlength=count + 1)[1:] * resolution**2
    peaks = ndimage.maximum(clearance, labels, index)
    positions = ndimage.maximum_position(clearance, labels, index)
    segments = []
    for label, area, peak, rc in zip(index, areas, peaks, positions, strict=True):
        width = 2.0 * float(peak)
        if peak >= HALL_CLEARANCE_M and area >= HALL_MIN_M2:
            kind = "hall"
        elif width <= CORRIDOR_MAX_WIDTH_M and area / max(width, resolution) ** 2 >= CORRIDOR_ELONGATION:
            kind = "corridor"
        else:
            kind = "room"
        segments.append(Segment(int(label), kind, float(area), (int(rc[0]), int(rc[1])), float(peak)))
    return segments


def find_places(
    free: np.ndarray,
    clearance: np.ndarray,
    labels: np.ndarray,
    segments: list[Segment],
    resolution: float,
    goal_clearance_m: float = 0.6,
    spacing_m: float = 3.0,
) -> list[tuple[str, str, float, float]]:
    """Destinations: (name, category, row, col), named "Room 1", "Hall 1", "Dead end 1" per category from north
    to south, then west to east (image rows, then columns)."""
    candidates = []  # (priority, category, row, col)
    for seg in segments:
        if (
            seg.kind in ("room", "hall")
            and seg.area_m2 >= MIN_ROOM_M2
            and seg.peak_clearance >= goal_clearance_m
        ):
            candidates.append(((KIND_ORDER[seg.kind], -seg.area_m2), seg.kind, *seg.peak_rc))
    corridors = {s.label for s in segments if s.kind == "corridor"}
    for (r, c), branch_px in _dead_ends(clearance >= goal_clearance_m):
        if labels[r, c] in corridors and branch_px * resolution >= MIN_DEAD_END_BRANCH_M:
            candidates.append(((KIND_ORDER["dead_end"], -branch_px), "dead_end", r, c))
    for r, c in peak_local_max(
        clearance, min_distance=max(1, round(spacing_m / resolution)), threshold_abs=HALL_CLEARANCE_M
    ).tolist():
        candidates.append(((KIND_ORDER["hall_centre"], -float(clearance[r, c])), "hall", r, c))
    candidates.sort()
    # Widen the spacing until the count fits the target density, so that the places spread over the building.
    most = max(MIN_PLACES, round(float(free.sum()) * resolution**2 / M2_PER_PLACE))
    kept = _spaced(candidates, spacing_m / resolution)
    spacing_px = spacing_m / resolution
    while len(kept) > most:
        spacing_px *= 1.05
        kept = _spaced(candidates, spacing_px)
    named = []
    for category, title in CATEGORY_TITLES.items():
        ours = sorted((r, c) for cat, r, c in kept if cat == category)
        named += [(f"{title} {i}", category, float(r), float(c)) for i, (r, c) in enumerate(ours, start=1)]
    return named


def _spaced(candidates: list, spacing_px: float) -> list[tuple[str, int, int]]:
    kept: list[tuple[str, int, int]] = []
    for _, category, r, c in candidates:
        if all(math.hypot(r - kr, c - kc) >= spacing_px for _, kr, kc in kept):
            kept.append((category, r, c))
    return kept


def _dead_ends(core: np.ndarray) -> list[tuple[tuple[int, int], int]]:
    """Tips of the skeleton of ``core`` with the length in pixels of the branch that ends there."""
    skeleton = skeletonize(core)
    degree = ndimage.convolve(skeleton.astype(np.int32), np.ones((3, 3), np.int32), mode="constant") - 1
    ends = np.argwhere(skeleton & (degree == 1))
    found = []
    for r, c in ends.tolist():
        found.append(((r, c), _branch_length(skeleton, degree, r, c)))
    return found


def _branch_length(skeleton: np.ndarray, degree: np.ndarray, r: int, c: int, limit: int = 10_000) -> int:
    """Pixels walked from a skeleton tip to the first junction (or the other end)."""
    previous, steps = (-1, -1), 0
    height, width = skeleton.shape
    while steps < limit:
        if degree[r, c] >= 3 and steps > 0:
            break
        step = None
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                nr, nc = r + dr, c + dc
                if (
                    (dr or dc)
                    and 0 <= nr < height
                    and 0 <= nc < width
                    and skeleton[nr, nc]
                    and (nr, nc) != previous
                ):
                    step = (nr, nc)
                    break
            if step is not None:
                break
        if step is None:
            break
        previous, (r, c), steps = (r, c), step, steps + 1
    return steps


def nearest_clear_pixel(
    free: np.ndarray,
    clearance: np.ndarray,
    rc: tuple[float, float],
    min_clearance_m: float,
    resolution: float,
    max_distance_m: float = 5.0,
) -> tuple[int, int] | None:
    """The free pixel with ``min_clearance_m`` clearance nearest to ``rc`` by a walk through free space (not
    through a wall), within ``max_distance_m``; None when there is none."""
    r0, c0 = int(round(rc[0])), int(round(rc[1]))
    reach = int(math.ceil(max_distance_m / resolution)) + 1
    rows = slice(max(0, r0 - reach), min(free.shape[0], r0 + reach + 1))
    cols = slice(max(0, c0 - reach), min(free.shape[1], c0 + reach + 1))
    window, room = free[rows, cols], clearance[rows, cols] >= min_clearance_m
    start = (r0 - rows.start, c0 - cols.start)
    if not (0 <= start[0] < window.shape[0] and 0 <= start[1] < window.shape[1]) or not window[start]:
        return None
    phi = np.ones(window.shape)
    phi[start] = -1.0
    walk = skfmm.distance(np.ma.MaskedArray(phi, mask=~window), dx=resolution)
    walk = np.abs(np.ma.filled(walk, np.inf))
    walk[~room] = np.inf
    best = np.unravel_index(int(np.argmin(walk)), walk.shape)
    if not np.isfinite(walk[best]) or walk[best] > max_distance_m:
        return None
    return int(best[0] + rows.start), int(best[1] + cols.start)
