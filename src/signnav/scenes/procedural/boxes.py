"""Rectangles and rows of rooms: the shapes procedural buildings are drawn with.

A ``Box`` is an axis-aligned rectangle (x0, y0, x1, y1) in metres, its corners snapped to the centimetre so
that rectangles sharing an edge share it exactly. A side is one of "N", "E", "S", "W".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Box = tuple[float, float, float, float]

# Heading across a door opening (corridor into room) for a room whose door is in its wall on this side.
INTO_ROOM = {"S": math.pi / 2, "N": -math.pi / 2, "W": 0.0, "E": math.pi}


def snap(value: float) -> float:
    """Round a coordinate to the centimetre, so that shared edges of rectangles coincide exactly."""
    return round(float(value), 2)


def make_box(x0: float, y0: float, x1: float, y1: float) -> Box:
    """An ordered, snapped rectangle."""
    return (snap(min(x0, x1)), snap(min(y0, y1)), snap(max(x0, x1)), snap(max(y0, y1)))


def box_center(box: Box) -> tuple[float, float]:
    return ((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0)


def box_size(box: Box) -> tuple[float, float]:
    return (box[2] - box[0], box[3] - box[1])


def merge_boxes(boxes: list[Box]) -> Box:
    """The bounding rectangle of several rectangles (neighbouring rooms merged into one)."""
    return make_box(
        min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes), max(b[3] for b in boxes)
    )


def shrink(box: Box, margin: float) -> Box:
    return (box[0] + margin, box[1] + margin, box[2] - margin, box[3] - margin)


@dataclass
class RoomSlot:
    """A room of a row along a corridor.

    Attributes:
        box: the room's floor.
        side: the room's wall that faces the corridor ("N", "E", "S" or "W"); its door is in that wall.
        segment: index of the run of rooms between two breaks (cross corridors, halls); neighbours in one
            segment may be merged into a larger room.
    """

    box: Box
    side: str
    segment: int

    @property
    def along(self) -> tuple[float, float]:
        """The extent of the door wall along the corridor."""
        return (self.box[0], self.box[2]) if self.side in "NS" else (self.box[1], self.box[3])


def split_span(
    length: float, wall: float, rng: np.random.Generator, w_min: float, w_max: float
) -> list[float]:
    """Widths of rooms that fill ``length`` exactly, with a wall of thickness ``wall`` between neighbours."""
    widths: list[float] = []
    remaining = length
    while remaining >= w_min:
        width = snap(rng.uniform(w_min, w_max))
        if remaining - width - wall < w_min:
            width = remaining
        widths.append(width)
        remaining -= width + wall
    return widths


def room_row(
    start: float,
    end: float,
    face: float,
    depth: float,
    side: str,
    wall: float,
    rng: np.random.Generator,
    widths: tuple[float, float],
    segment: int,
) -> list[RoomSlot]:
    """Rooms along a corridor face, from ``start`` to ``end`` along it.

    Args:
        face: the corridor's wall face (a y for "N"/"S" rows, an x for "E"/"W" rows).
        side: the rooms' door wall: "S" puts the rooms north of the face, "N" south, "W" east, "E" west.
        wall: thickness of the wall band between the corridor and the rooms, and between rooms.
    """
    slots = []
    position = start
    for width in split_span(end - start, wall, rng, *widths):
        a, b = position, position + width
        near = face + wall if side in "SW" else face - wall
        far = near + depth if side in "SW" else near - depth
        box = make_box(a, near, b, far) if side in "NS" else make_box(near, a, far, b)
        slots.append(RoomSlot(box, side, segment))
        position = b + wall
    return slots


def spread_picks(
    points: np.ndarray, wanted: int, rng: np.random.Generator, avoid: np.ndarray | None = None
) -> list[int]:
    """Indices of up to ``wanted`` of ``points`` (N, 2), each far from those picked before and from ``avoid``.

    Farthest-point sampling with a random weight per point, so that the picks spread over the building but
    differ between buildings.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(points) == 0 or wanted <= 0:
        return []
    weights = rng.uniform(0.7, 1.0, len(points))
    avoid = np.zeros((0, 2)) if avoid is None else np.asarray(avoid, dtype=np.float64).reshape(-1, 2)
    nearest = np.full(len(points), 1e9)
    for p in avoid:
        nearest = np.minimum(nearest, np.hypot(*(points - p).T))
    picks: list[int] = []
    for _ in range(min(wanted, len(points))):
        i = int(np.argmax(nearest * weights))
        picks.append(i)
        nearest = np.minimum(nearest, np.hypot(*(points - points[i]).T))
        nearest[i] = -1.0
    return picks


def spread_mix(counts: dict[str, int], rng: np.random.Generator) -> list[str]:
    """A sequence holding each key ``counts[key]`` times, each key spread evenly along it (random phases)."""
    keyed = []
    for name, count in counts.items():
        phase = rng.random()
        keyed += [((j + phase) / count, rng.random(), name) for j in range(count)]
    return [name for _, _, name in sorted(keyed)]


def wall_point(box: Box, side: str) -> tuple[float, float]:
    """The middle of the wall on ``side`` ("N", "E", "S" or "W") of ``box``."""
    cx, cy = box_center(box)
    return {"S": (cx, box[3]), "N": (cx, box[1]), "W": (box[2], cy), "E": (box[0], cy)}[side]


def inside_point(box: Box, side: str, distance: float) -> tuple[float, float]:
    """The point ``distance`` inside the door wall on ``side``, at the middle of the wall."""
    cx, cy = box_center(box)
    return {
        "S": (cx, box[1] + distance),
        "N": (cx, box[3] - distance),
        "W": (box[0] + distance, cy),
        "E": (box[2] - distance, cy),
    }[side]
