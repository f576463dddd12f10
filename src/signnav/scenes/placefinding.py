"""Rooms, halls, corridors and destinations found in a free-space mask, in pixel coordinates.

Everything here works on a (H, W) bool mask of free pixels (row 0 at the top) and its clearance field; the
caller turns pixels into world coordinates. Used by :mod:`signnav.scenes.mapimport`.

Segmentation: a watershed of the clearance field (distance to the nearest wall) from its maxima splits the
free space at its narrow passages. Two neighbouring basins are one space when the clearance at the passage
between them is at least ``MERGE_RATIO`` of the larger basin's peak (a corridor cut by noise into pieces, a
room cut by a desk), or when the passage is wider than any corridor and nearly as wide as the smaller basin (a
hall's corner behind a pillar); tiny basins join their widest neighbour. A door, a fraction of both rooms'
widths, keeps them apart, and so does a corridor's end opening into a hall. Each segment is then a hall (wide
and large), a corridor (long and narrow) or a room.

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
OPEN_PASSAGE_M = 1.5
OPEN_RATIO = 0.75
MIN_SEGMENT_M2 = 3.0
MIN_ROOM_M2 = 5.0
HALL_CLEARANCE_M = 2.0
HALL_MIN_M2 = 40.0
CORRIDOR_MAX_WIDTH_M = 3.0
CORRIDOR_ELONGATION = 3.0
MIN_DEAD_END_BRANCH_M = 3.0
SPUR_M = 0.5
PEAK_DYNAMIC_M = 0.1
KIND_ORDER = {"hall": 0, "dead_end": 1, "room": 2}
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
    """(H, W) distance in metres from each free pixel's centre to the nearest non-free pixel's edge; 0
    outside."""
    distance_px = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1]
    return np.where(free, (distance_px - 0.5) * resolution, 0.0)


def segment_free_space(
    free: np.ndarray, clearance: np.ndarray, resolution: float
) -> tuple[np.ndarray, list[Segment]]:
    """Split the free space at narrow passages. Returns the (H, W) int label image (0 outside) and
    segments."""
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
        if ra != rb and _one_space(saddle, peak[ra], peak[rb]):
            join(ra, rb)
    for a, b, _ in pairs:
        ra, rb = root(a), root(b)
        if ra != rb and min(area[ra], area[rb]) < MIN_SEGMENT_M2:
            join(ra, rb) if area[ra] >= area[rb] else join(rb, ra)
    roots = np.array([root(k) for k in range(count + 1)])
    _, compact = np.unique(roots, return_inverse=True)  # root 0 (outside) stays 0: it is the smallest
    return compact[basins].astype(np.int32)


def _one_space(saddle: float, peak_a: float, peak_b: float) -> bool:
    """Whether a passage of half-width ``saddle`` joins two basins into one space rather than parting them."""
    if saddle >= MERGE_RATIO * max(peak_a, peak_b):
        return True  # pieces of one corridor, or of one room
    # Wider than any corridor or door, and nearly as wide as the smaller basin: a corner of a hall, say,
    # behind a pillar.
    return saddle >= OPEN_PASSAGE_M and saddle >= OPEN_RATIO * min(peak_a, peak_b)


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
    """Destinations: (name, category, row, col), named "Room 1", "Hall 1", "Dead end 1" per category from
    north to south, then west to east (image rows, then columns)."""
    candidates = []  # (priority, category, row, col)
    for seg in segments:
        if (
            seg.kind in ("room", "hall")
            and seg.area_m2 >= MIN_ROOM_M2
            and seg.peak_clearance >= goal_clearance_m
        ):
            candidates.append(((KIND_ORDER[seg.kind], -seg.area_m2), seg.kind, *seg.peak_rc))
    corridors = {s.label for s in segments if s.kind == "corridor"}
    for (r, c), branch_px in _dead_ends(clearance >= goal_clearance_m, resolution):
        if labels[r, c] in corridors and branch_px * resolution >= MIN_DEAD_END_BRANCH_M:
            candidates.append(((KIND_ORDER["dead_end"], -branch_px), "dead_end", r, c))
    candidates.sort()
    most = max(MIN_PLACES, round(float(free.sum()) * resolution**2 / M2_PER_PLACE))
    spacing_px = spacing_m / resolution
    kept = _spaced(candidates, spacing_px, [])
    # Too many: widen the spacing so that those kept spread over the building. Too few: add hall centres.
    while len(kept) > most:
        spacing_px *= 1.05
        kept = _spaced(candidates, spacing_px, [])
    centres = peak_local_max(
        clearance, min_distance=max(1, round(spacing_px)), threshold_abs=HALL_CLEARANCE_M
    )
    fill = sorted(((-float(clearance[r, c]),), "hall", r, c) for r, c in centres.tolist())
    kept = _spaced(fill, spacing_px, kept)[:most] if len(kept) < most else kept
    named = []
    for category, title in CATEGORY_TITLES.items():
        ours = sorted((r, c) for cat, r, c in kept if cat == category)
        named += [(f"{title} {i}", category, float(r), float(c)) for i, (r, c) in enumerate(ours, start=1)]
    return named


def _spaced(
    candidates: list, spacing_px: float, kept: list[tuple[str, int, int]]
) -> list[tuple[str, int, int]]:
    """``kept`` and, in order, each candidate at least ``spacing_px`` from all kept before it."""
    kept = list(kept)
    for _, category, r, c in candidates:
        if all(math.hypot(r - kr, c - kc) >= spacing_px for _, kr, kc in kept):
            kept.append((category, r, c))
    return kept


def _dead_ends(core: np.ndarray, resolution: float) -> list[tuple[tuple[int, int], int]]:
    """Tips of the skeleton of ``core`` with the length in pixels of the branch that ends there."""
    skeleton = skeletonize(core)
    # Trim spurs shorter than SPUR_M (the fork a skeleton makes at a corridor's square end, noise): each round
    # takes one pixel off every tip, so a long branch loses as much and a short spur vanishes.
    for _ in range(max(1, round(SPUR_M / resolution))):
        skeleton = skeleton & (_skeleton_degree(skeleton) >= 2)
    degree = _skeleton_degree(skeleton)
    return [
        ((r, c), _branch_length(skeleton, degree, r, c)) for r, c in np.argwhere(skeleton & (degree == 1))
    ]


def _skeleton_degree(skeleton: np.ndarray) -> np.ndarray:
    """Number of 8-neighbours on the skeleton of every pixel."""
    return ndimage.convolve(skeleton.astype(np.int32), np.ones((3, 3), np.int32), mode="constant") - skeleton


def _branch_length(skeleton: np.ndarray, degree: np.ndarray, r: int, c: int) -> int:
    """Pixels walked from a skeleton tip to the first junction (or the branch's other end)."""
    seen = {(r, c)}
    height, width = skeleton.shape
    while degree[r, c] < 3 or len(seen) == 1:
        ahead = [
            (r + dr, c + dc)
            for dr in (-1, 0, 1)
            for dc in (-1, 0, 1)
            if 0 <= r + dr < height and 0 <= c + dc < width and skeleton[r + dr, c + dc]
        ]
        ahead = [rc for rc in ahead if rc not in seen]
        if not ahead:
            break
        r, c = ahead[0]
        seen.add((r, c))
    return len(seen) - 1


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
    r0, c0 = _nearest_free(free, rc)
    reach = int(math.ceil(max_distance_m / resolution)) + 1
    rows = slice(max(0, r0 - reach), min(free.shape[0], r0 + reach + 1))
    cols = slice(max(0, c0 - reach), min(free.shape[1], c0 + reach + 1))
    window, room = free[rows, cols], clearance[rows, cols] >= min_clearance_m
    start = (r0 - rows.start, c0 - cols.start)
    if not window[start]:
        return None
    phi = np.ones(window.shape)
    phi[start] = -1.0
    try:
        walk = skfmm.distance(np.ma.MaskedArray(phi, mask=~window), dx=resolution)
    except ValueError:  # a start pixel walled in on all sides: there is no front to march
        return None
    walk = np.abs(np.ma.filled(walk, np.inf))
    walk[~room] = np.inf
    best = np.unravel_index(int(np.argmin(walk)), walk.shape)
    if not np.isfinite(walk[best]) or walk[best] > max_distance_m:
        return None
    return int(best[0] + rows.start), int(best[1] + cols.start)


def _nearest_free(free: np.ndarray, rc: tuple[float, float]) -> tuple[int, int]:
    """The free pixel nearest to fractional (row, col): the point's own pixel unless rounding put it on a
    wall."""
    r, c = int(round(rc[0])), int(round(rc[1]))
    r0, c0 = max(0, r - 2), max(0, c - 2)
    near = np.argwhere(free[r0 : r + 3, c0 : c + 3]) + (r0, c0)
    if len(near) == 0:
        return min(max(r, 0), free.shape[0] - 1), min(max(c, 0), free.shape[1] - 1)
    best = near[np.argmin(np.hypot(near[:, 0] - rc[0], near[:, 1] - rc[1]))]
    return int(best[0]), int(best[1])
