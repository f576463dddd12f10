"""Furniture of an airport terminal: check-in islands, pillars, gate seating, lanes, carousels, tables.

Every piece goes through :meth:`PlanBuilder.add_obstacle`, which drops a piece that would narrow a passage
below 1.2 m or stand near a goal or a door; the patterns here only propose.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from signnav.scenes.procedural.boxes import Box, box_size
from signnav.scenes.procedural.builder import PlanBuilder

Frame = Callable[[float, float], tuple[float, float]]


def checkin_hall(b: PlanBuilder, hall: Box, islands: list[float], desk: tuple[float, float]) -> None:
    """Check-in islands (long counters, north-south), an information desk, a pillar grid, entrance benches."""
    x0, y0, x1, y1 = hall
    width, depth = box_size(hall)
    island_len = depth - 7.0
    for x in islands:
        b.add_rect_obstacle("counter", (x, y0 + 4.0 + island_len / 2), (1.0, island_len))
    b.add_rect_obstacle("counter", desk, (2.4, 0.9))
    pillar_grid(b, hall, spacing=10.0, size=0.8)
    for fx in (0.08, 0.5, 0.92):
        b.add_rect_obstacle("bench", (x0 + fx * width, y0 + 1.5), (2.4, 0.5))
    for cx, cy in ((x0 + 1.8, y1 - 1.8), (x1 - 1.8, y1 - 1.8)):
        b.add_round_obstacle("planter", (cx, cy), 0.5)


def pillar_grid(b: PlanBuilder, box: Box, spacing: float, size: float) -> None:
    """Square pillars on a grid about ``spacing`` apart, centred in ``box``."""
    width, depth = box_size(box)
    nx, ny = max(1, int(width / spacing)), max(1, int(depth / spacing))
    for i in range(nx):
        for j in range(ny):
            centre = (box[0] + width * (i + 0.5) / nx, box[1] + depth * (j + 0.5) / ny)
            b.add_rect_obstacle("pillar", centre, (size, size))


def carousels(b: PlanBuilder, box: Box, xs: list[float]) -> None:
    """Baggage carousels: long low islands running north-south."""
    depth = box_size(box)[1]
    if depth - 7.0 < 3.0:
        return
    for x in xs:
        b.add_rect_obstacle("clutter", (x, box[1] + depth * 0.55), (1.8, depth - 7.0), height=0.6)


def lanes(b: PlanBuilder, box: Box, length: float, width: float, pitch: float) -> None:
    """A row of north-south counters across a checkpoint: x-ray belts or passport booths."""
    x0, y0, x1, y1 = box
    cy = (y0 + y1) / 2
    for x in np.arange(x0 + 1.3 + width / 2, x1 - 1.2 - width / 2, pitch):
        b.add_rect_obstacle("counter", (float(x), cy), (width, length))


def colonnade(b: PlanBuilder, box: Box, rng: np.random.Generator) -> None:
    """Pillars along a concourse or pier (two rows when wide, else one), benches and planters between them."""
    x0, y0, x1, y1 = box
    along_x = (x1 - x0) >= (y1 - y0)
    length, breadth = ((x1 - x0), (y1 - y0)) if along_x else ((y1 - y0), (x1 - x0))
    lines = (1 / 3, 2 / 3) if breadth >= 12.0 else (0.5,)
    spacing = float(rng.uniform(10.0, 13.0))
    count = max(1, int(length / spacing))

    def at(u: float, v: float) -> tuple[float, float]:
        return (x0 + u, y0 + v) if along_x else (x0 + v, y0 + u)

    def size(su: float, sv: float) -> tuple[float, float]:
        return (su, sv) if along_x else (sv, su)

    for i in range(count):
        u = length * (i + 0.5) / count
        for f in lines:
            b.add_rect_obstacle("pillar", at(u, breadth * f), (0.8, 0.8))
        if i + 1 < count:
            mid = length * (i + 1) / count
            if rng.random() < 0.5:
                b.add_rect_obstacle("bench", at(mid, breadth / 2), size(2.4, 0.5))
            else:
                b.add_round_obstacle("planter", at(mid, breadth / 2), 0.5)


def gate_frame(
    box: Box, side: str
) -> tuple[Frame, Callable[[float, float], tuple[float, float]], float, float]:
    """A local frame of a room entered through its wall ``side``: u along that wall, v inwards from it.

    Returns (point(u, v) -> (x, y), size(su, sv) -> (w, h), width along u, depth along v).
    """
    x0, y0, x1, y1 = box
    if side in "NS":
        width, depth = x1 - x0, y1 - y0

        def point(u: float, v: float) -> tuple[float, float]:
            return (x0 + u, y0 + v if side == "S" else y1 - v)

        return point, (lambda su, sv: (su, sv)), width, depth
    width, depth = y1 - y0, x1 - x0

    def point_ew(u: float, v: float) -> tuple[float, float]:
        return (x0 + v if side == "W" else x1 - v, y0 + u)

    return point_ew, (lambda su, sv: (sv, su)), width, depth


def gate_seating(b: PlanBuilder, box: Box, side: str, gates: tuple[float, ...]) -> None:
    """A counter by each jet bridge door, and double rows of benches between them and the concourse.

    ``gates`` are the gates' positions along the door wall, as fractions of its width.
    """
    point, size, width, depth = gate_frame(box, side)
    for f in gates:
        # Beside the jet bridge door, on the side towards the middle of the room.
        u = width * f + (1.6 if f < 0.5 else -1.6)
        b.add_rect_obstacle("counter", point(u, depth - 1.6), size(2.0, 0.8))
    v = 3.8
    while v + 0.55 <= depth - 2.0 - 1.2:
        half = (width - 2.8 - 1.4) / 2
        if half >= 1.5:
            for u in (1.4 + half / 2, width - 1.4 - half / 2):
                b.add_rect_obstacle("bench", point(u, v), size(half, 1.1))
        v += 1.1 + 1.3


def tables(b: PlanBuilder, box: Box) -> None:
    """Cafe tables on a 2.2 m grid, kept 1.2 m from the walls."""
    x0, y0, x1, y1 = box
    for x in np.arange(x0 + 1.7, x1 - 1.65, 2.2):
        for y in np.arange(y0 + 1.7, y1 - 1.65, 2.2):
            b.add_rect_obstacle("clutter", (float(x), float(y)), (0.9, 0.9), height=0.75)


def shelves(b: PlanBuilder, box: Box, side: str) -> None:
    """Shop shelving: rows running in from the shopfront, 1.4 m aisles, the front 2.5 m kept clear."""
    point, size, width, depth = gate_frame(box, side)
    length = depth - 2.5 - 1.2
    if length < 1.0:
        return
    for u in np.arange(1.5, width - 1.45, 2.0):
        b.add_rect_obstacle("clutter", point(float(u), 2.5 + length / 2), size(0.6, length), height=1.6)


def checkin_islands(hall: Box) -> list[float]:
    """x of the check-in islands (counters running north-south), 8 m apart in the west two thirds of the
    hall."""
    width, depth = box_size(hall)
    if depth < 9.0:
        return []
    return [float(x) for x in np.arange(hall[0] + 5.0, hall[0] + 0.65 * width, 8.0)]


def information_desk(hall: Box) -> tuple[float, float]:
    """Centre of the information desk: in the east of the hall, near the entrances."""
    return (hall[0] + 0.83 * box_size(hall)[0], hall[1] + 5.0)


def carousel_xs(baggage: Box) -> list[float]:
    """x of the baggage carousels, about 8 m apart."""
    width = box_size(baggage)[0]
    count = max(1, int((width - 4.0) / 8.0))
    return [baggage[0] + width * (i + 1) / (count + 1) for i in range(count)]


def gate_fractions(width: float) -> tuple[float, ...]:
    """Where the gates of a seating area ``width`` wide are, as fractions of its width."""
    return (0.25, 0.75) if width >= 10.0 else (0.5,)
