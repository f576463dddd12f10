"""Airport terminals: a wide concourse with gates on both sides, piers off it, a check-in hall, security.

Seen from above (x east along the concourse, y north, airside up)::

          [G][G]|  Pier A  |[G][G]            [G][G]|  Pier B  |[G]
    [G][G][shop]|          |[G][toil][G][G][lifts]  |          |[G][G]
    ==================== Concourse (8-20 m wide) =====================
    [G][G][G][shop][duty][ Security ][shops][ Passport ][toil][G][G][G]
                   [  Departures Hall  (check-in)  ][ Baggage Claim ]
                          entrances                    arrivals exit

The loop Departures Hall - Security - Concourse - Passport Control - Baggage Claim - Departures Hall makes the
terminal one ring; piers and the concourse ends are dead ends lined with gates.

The layout is drawn by :mod:`signnav.scenes.procedural.airport_layout`'s :func:`sample_layout`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator

import numpy as np

from signnav.scenes.procedural import airport_furniture as furniture
from signnav.scenes.procedural.airport_layout import (
    AirportLayout,
    landside_boxes,
    length_bounds,
    sample_layout,
)
from signnav.scenes.procedural.boxes import (
    INTO_ROOM,
    Box,
    box_center,
    box_size,
    inside_point,
    make_box,
    room_row,
    snap,
    spread_mix,
    wall_point,
)
from signnav.scenes.procedural.builder import PlanBuilder
from signnav.scenes.procedural.names import AIRPORT_LANDSIDE, AIRPORT_SERVICES, NameDeck, letter

# What the generator (:mod:`signnav.scenes.procedural.generator`) calls on each kind's module.
__all__ = ["OBSTACLE_SHARE", "build_structure", "furnish", "length_bounds", "sample_layout"]

OBSTACLE_SHARE = 0.05  # expected share of the free space under furniture
CONCOURSE_MIX = {"gate": 5, "shop": 3, "toilets": 1, "lifts": 1, "service": 1}
PIER_MIX = {"gate": 6, "shop": 1, "toilets": 1}
BAND_MIX = {"shop": 5, "toilets": 2, "service": 2, "lifts": 1}


class _Units:
    """Hands out what the next unit along a frontage is: a gate, a shop, toilets, lifts or a service."""

    def __init__(self, mix: dict[str, int], rng: np.random.Generator) -> None:
        sequence = spread_mix({k: 2 * v for k, v in mix.items()}, rng)
        first = sequence.index("gate") if "gate" in sequence else 0
        self._cycle: Iterator[str] = itertools.cycle(sequence[first:] + sequence[:first])

    def next(self) -> str:
        return next(self._cycle)


def build_structure(lay: AirportLayout, length: float) -> PlanBuilder:
    """The terminal for a concourse ``length`` long: halls, security, concourse, piers and every unit."""
    b = PlanBuilder(lay.wall, lay.wall_height)
    names = _Names(np.random.default_rng([lay.seed, 1]))
    t, gd = lay.wall, lay.gate_size[1]
    hall, baggage, security, passport = landside_boxes(lay)
    shortest = passport[2] - security[0] + 2.0
    cx0 = snap(security[0] - 1.0 - max(0.0, length - shortest) * lay.concourse_offset)
    cy0 = snap(security[3] + t)
    concourse = make_box(cx0, cy0, cx0 + max(length, shortest), cy0 + lay.concourse_width)
    index = b.add_region("Concourse", "concourse", concourse)
    b.hint("concourse", concourse)
    for x in np.arange(concourse[0] + 20.0, concourse[2] - 12.0, 35.0):
        kiosk = (float(x), concourse[1] + 0.5 * lay.concourse_width - 1.0)
        b.add_place("Information", "named", kiosk, index, repeatable=True)
        b.hint("kiosk", make_box(kiosk[0] - 1.0, kiosk[1] + 1.3, kiosk[0] + 1.0, kiosk[1] + 2.1))
    _landside(b, lay, hall, baggage, cy0 - 2 * t - gd, names)
    _checkpoints(b, hall, security, passport)
    band = _Units(BAND_MIX, np.random.default_rng([lay.seed, 2]))
    airside = _Units(CONCOURSE_MIX, np.random.default_rng([lay.seed, 3]))
    face_s, depth = concourse[1], lay.band_depth
    _frontage(b, lay, (max(concourse[0], hall[0]), security[0] - t), face_s, "N", depth, band, names)
    _frontage(b, lay, (security[2] + t, passport[0] - t), face_s, "N", depth, band, names)
    _frontage(b, lay, (passport[2] + t, min(concourse[2], baggage[2])), face_s, "N", depth, band, names)
    _frontage(b, lay, (concourse[0], hall[0] - t), face_s, "N", gd, airside, names)
    _frontage(b, lay, (baggage[2] + t, concourse[2]), face_s, "N", gd, airside, names)
    breaks = _piers(b, lay, concourse, _Units(PIER_MIX, np.random.default_rng([lay.seed, 4])), names)
    start = concourse[0]
    for a, c in [*breaks, (concourse[2], concourse[2])]:
        _frontage(b, lay, (start, a), concourse[3], "S", gd, airside, names)
        start = c
    if lay.end_gate:
        _concourse_end(b, lay, concourse, names)
    return b


class _Names:
    """Unique names for the units: gates numbered in order, shops and services from the decks."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.gate = itertools.count(int(rng.choice([1, 1, 10, 20, 30])))
        self.shops = NameDeck(AIRPORT_SERVICES, rng, "Shop", lead=3)
        self.landside = NameDeck(AIRPORT_LANDSIDE, rng, "Service")


def _landside(
    b: PlanBuilder, lay: AirportLayout, hall: Box, baggage: Box, rooms_top: float, names: _Names
) -> None:
    """Departures hall (check-in), baggage claim, the door between them, entrances, landside rooms."""
    hall_index = b.add_region("Departures Hall", "hall", hall)
    b.hint("checkin", hall)
    width, depth = box_size(hall)
    for f in (1 / 3, 2 / 3):
        b.wall_door((hall[0] + f * width, hall[1]), math.pi / 2, 3.0)
    b.add_place("Main Exit", "exit", (hall[0] + width / 3, hall[1] + 1.5), hall_index, search=hall)
    islands = furniture.checkin_islands(hall)
    for i, x in enumerate(islands or [hall[0] - 1.5]):
        name = "Check-in" if len(islands) < 2 else f"Check-in {letter(i)}"
        b.add_place(name, "named", (x + 4.0, hall[1] + 0.55 * depth), hall_index, search=hall)
    desk = furniture.information_desk(hall)
    b.add_place("Information", "named", (desk[0], desk[1] - 1.7), hall_index, repeatable=True, search=hall)
    bag_index = b.add_region("Baggage Claim", "hall", baggage)
    b.hint("baggage", baggage)
    b.open_door(baggage, "W", baggage[1] + 0.3 * depth, 3.0)
    b.wall_door((box_center(baggage)[0], baggage[1]), math.pi / 2, 3.0)
    belts = furniture.carousel_xs(baggage)
    goal_x = (baggage[0] + belts[0] - 0.9) / 2 if belts else box_center(baggage)[0]
    b.add_place("Baggage Claim", "named", (goal_x, box_center(baggage)[1]), bag_index, search=baggage)
    for i, x in enumerate(belts if len(belts) > 1 else []):
        b.add_place(
            f"Belt {i + 1}", "named", (x + 2.6, box_center(baggage)[1] + 2.0), bag_index, search=baggage
        )
    b.add_place(
        "Arrivals Exit", "exit", (box_center(baggage)[0], baggage[1] + 1.5), bag_index, search=baggage
    )
    if lay.landside_rooms:
        _landside_rooms(b, lay, hall, "E", rooms_top, names)
        _landside_rooms(b, lay, baggage, "W", rooms_top, names)


def _landside_rooms(
    b: PlanBuilder, lay: AirportLayout, hall: Box, side: str, top: float, names: _Names
) -> None:
    """Rooms along the outer wall of a landside hall (west of check-in, east of baggage claim), facing in."""
    t, depth = lay.wall, min(6.0, lay.gate_size[1])
    face = hall[0] if side == "E" else hall[2]
    slots = room_row(
        hall[1] + 1.0,
        min(hall[3] - 1.0, top),
        face,
        depth,
        side,
        t,
        np.random.default_rng([lay.seed, 5]),
        (4.0, 5.0),
        0,
    )
    for slot in slots:
        b.open_place_room(slot, names.landside.draw(), "named", "room", 1.6)


def _checkpoints(b: PlanBuilder, hall: Box, security: Box, passport: Box) -> None:
    """Security (hall to concourse) and passport control (concourse to baggage claim)."""
    index = b.add_region("Security", "hall", security)
    b.hint("security", security)
    opening = max(1.2, min(6.0, box_size(security)[0] - 1.0))
    b.open_door(security, "S", box_center(security)[0], opening)
    b.open_door(security, "N", box_center(security)[0], opening)
    b.add_place("Security", "named", (box_center(security)[0], security[1] + 1.2), index, search=security)
    index = b.add_region("Passport Control", "hall", passport)
    b.hint("passport", passport)
    opening = max(1.2, min(4.0, box_size(passport)[0] - 1.0))
    b.open_door(passport, "N", box_center(passport)[0], opening)
    b.open_door(passport, "S", box_center(passport)[0], opening)
    b.add_place(
        "Passport Control", "named", (box_center(passport)[0], passport[3] - 1.2), index, search=passport
    )


def _frontage(
    b: PlanBuilder,
    lay: AirportLayout,
    span: tuple[float, float],
    face: float,
    side: str,
    depth: float,
    units: _Units,
    names: _Names,
) -> None:
    """Units side by side along a concourse or pier wall: gates, shops, toilets, lift lobbies, services.

    ``side`` is the units' door wall as in :func:`~signnav.scenes.procedural.builder.room_row`.
    """
    t = lay.wall
    position, end = span
    while True:
        kind = units.next()
        width = _unit_width(kind, lay)
        if end - position < width:
            # The last unit takes what is left: a narrow gate if there is room for seats, else a shop.
            kind = "gate" if kind == "gate" and end - position >= 6.0 else "shop"
            width = end - position
            if width < 4.0:
                return
        a, c = position, position + width
        near = face + t if side in "SW" else face - t
        unit_depth = depth if kind == "gate" else min(depth, _unit_depth(kind, lay))
        far = near + unit_depth if side in "SW" else near - unit_depth
        box = make_box(a, near, c, far) if side in "NS" else make_box(near, a, far, c)
        _unit(b, kind, box, side, names)
        position = c + t


def _unit_width(kind: str, lay: AirportLayout) -> float:
    widths = {"shop": 6.0, "toilets": 4.0, "lifts": 5.0, "service": 8.0}
    return lay.gate_size[0] if kind == "gate" else snap(max(3.5, widths[kind] * lay.unit_scale))


def _unit_depth(kind: str, lay: AirportLayout) -> float:
    """Shops and services are shallower than gates: back-of-house behind them is solid."""
    depths = {"shop": 6.0, "toilets": 5.0, "lifts": 4.5, "service": 8.0}
    return snap(max(4.0, depths[kind] * lay.unit_scale))


def _unit(b: PlanBuilder, kind: str, box: Box, side: str, names: _Names) -> None:
    """One unit off a concourse or pier, with its opening, its place and what the furnishing step needs."""
    along = box_center(box)[0] if side in "NS" else box_center(box)[1]
    width = box_size(box)[0] if side in "NS" else box_size(box)[1]
    inward = INTO_ROOM[side]
    back = wall_point(box, side)
    if kind == "gate":
        _gate(b, box, side, names)
    elif kind == "lifts":
        index = b.add_region("Lift Lobby", "lobby", box)
        b.open_door(box, side, along, width - 1.0)
        for f in (-0.25, 0.25):
            offset = (f * width, 0.0) if side in "NS" else (0.0, f * width)
            b.wall_door((back[0] + offset[0], back[1] + offset[1]), inward + math.pi, 1.2)
        b.add_place("Lifts", "lifts", box_center(box), index, repeatable=True, search=box)
    else:
        name = "Toilets" if kind == "toilets" else names.shops.draw()
        index = b.add_region(name, "room", box)
        b.open_door(box, side, along, 1.2 if kind == "toilets" else min(3.0, width - 1.5))
        category = (
            "toilets" if kind == "toilets" else ("cafe" if name in ("Cafe", "Bar", "Restaurant") else "named")
        )
        b.add_place(
            name,
            category,
            box_center(box),
            index,
            repeatable=kind == "toilets",
            search=box,
            names_region=True,
        )
        if name in ("Food Court", "Cafe", "Bar", "Restaurant"):
            b.hint("tables", box, side)
        elif kind != "toilets":
            b.hint("shelves", box, side)


def _gate(b: PlanBuilder, box: Box, side: str, names: _Names) -> None:
    """A gate's seating area; a wide one is shared by two gates ("Gate 23", "Gate 24"), each with a jet
    bridge."""
    width = box_size(box)[0] if side in "NS" else box_size(box)[1]
    along = box_center(box)[0] if side in "NS" else box_center(box)[1]
    fractions = furniture.gate_fractions(width)
    numbers = [next(names.gate) for _ in fractions]
    name = f"Gate {numbers[0]}" if len(numbers) == 1 else f"Gates {numbers[0]}-{numbers[-1]}"
    index = b.add_region(name, "gate", box)
    b.open_door(box, side, along, max(1.0, width - 2.0))
    inward = INTO_ROOM[side]
    for number, f in zip(numbers, fractions, strict=True):
        shift = (f - 0.5) * width
        offset = (shift, 0.0) if side in "NS" else (0.0, shift)
        back, goal = wall_point(box, side), inside_point(box, side, 2.0)
        b.wall_door((back[0] + offset[0], back[1] + offset[1]), inward + math.pi, 1.2)  # the jet bridge door
        b.add_place(
            f"Gate {number}",
            "gate",
            (goal[0] + offset[0], goal[1] + offset[1]),
            index,
            search=box,
            names_region=len(numbers) == 1,
        )
    b.hint("gate", box, side)


def _piers(b: PlanBuilder, lay: AirportLayout, concourse: Box, units: _Units, names: _Names) -> list:
    """Piers north off the concourse, gates down both sides and one at the end; returns their x spans."""
    t, (gw, gd), pw = lay.wall, lay.gate_size, lay.pier_width
    length = concourse[2] - concourse[0]
    count = max(1, min(lay.piers, int(length / (pw + 2 * gd + gw + 4 * t))))
    pier_len = snap(np.clip(lay.pier_ratio * length, gd + 2 * t + 5.0, 150.0))
    spans = []
    for i in range(count):
        x = snap(concourse[0] + length * (i + 0.5) / count - pw / 2)
        pier = make_box(x, concourse[3], x + pw, concourse[3] + pier_len)
        b.add_region(f"Pier {letter(i)}", "pier", pier)
        b.hint("pier", pier)
        side_span = (concourse[3] + 2 * t + gd, pier[3])
        _frontage(b, lay, side_span, pier[0], "E", gd, units, names)
        _frontage(b, lay, side_span, pier[2], "W", gd, units, names)
        end_gate = make_box(pier[0], pier[3] + t, pier[2], pier[3] + t + gd)
        _unit(b, "gate", end_gate, "S", names)
        spans.append((x - t, x + pw + t))
    return spans


def _concourse_end(b: PlanBuilder, lay: AirportLayout, concourse: Box, names: _Names) -> None:
    """A gate across the east end of the concourse: the concourse ends at its seats."""
    gd = lay.gate_size[1]
    end = make_box(concourse[2] + lay.wall, concourse[1], concourse[2] + lay.wall + gd, concourse[3])
    _unit(b, "gate", end, "W", names)


def furnish(b: PlanBuilder, lay: AirportLayout, rng: np.random.Generator) -> None:
    """Pillars, check-in islands, seating, counters, carousels, booths and tables."""
    for hall, _ in b.hinted("checkin"):
        furniture.checkin_hall(b, hall, furniture.checkin_islands(hall), furniture.information_desk(hall))
    for box, _ in b.hinted("baggage"):
        furniture.carousels(b, box, furniture.carousel_xs(box))
    for box, _ in b.hinted("security"):
        furniture.lanes(b, box, length=2.8, width=0.8, pitch=2.2)
    for box, _ in b.hinted("passport"):
        furniture.lanes(b, box, length=1.4, width=1.2, pitch=2.6)
    for box, _ in [*b.hinted("concourse"), *b.hinted("pier")]:
        furniture.colonnade(b, box, rng)
    for box, side in b.hinted("gate"):
        size = box_size(box)
        furniture.gate_seating(b, box, side, furniture.gate_fractions(size[0] if side in "NS" else size[1]))
    for box, _ in b.hinted("kiosk"):
        b.add_rect_obstacle("counter", box_center(box), box_size(box))
    for box, _ in b.hinted("tables"):
        furniture.tables(b, box)
    for box, side in b.hinted("shelves"):
        furniture.shelves(b, box, side)
