"""Office floors: a grid of corridors around solid cores of lifts and stairs, open-plan bays, meeting rooms.

Seen from above (x east, y north), for one core band::

    [office][office][meet][office][office][office]    rooms along the facade, facing the open plan
    [ Open Plan West  ]|[ Open Plan  ]|[ Open Plan East ]   bays with desks, partition walls between
    ========================= Corridor =========================
    || [meet][kit] |lobby|[CORE]| [toil][meet] |lobby|[CORE]| ||   core band: rooms back to back,
    || [room][meet] |     |[    ]| [prnt][room] |     |[    ]| ||   lift lobbies beside the cores
    ========================= Corridor =========================
    [ Open Plan  ]|[ RECEPTION ]|[ Open Plan ]        the reception opens on the south facade

Larger floors stack more core bands, with open plan between them reached from both corridors. The corridors
around each band form a ring (when both end links exist) and the lift lobbies make a ladder of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from signnav.scenes.procedural.boxes import (
    Box,
    RoomSlot,
    box_center,
    box_size,
    make_box,
    room_row,
    shrink,
    snap,
    spread_mix,
    spread_picks,
)
from signnav.scenes.procedural.builder import PlanBuilder
from signnav.scenes.procedural.config import ProceduralConfig
from signnav.scenes.procedural.names import OFFICE_SERVICES, OFFICE_TREES, NameDeck, letter, room_number

OBSTACLE_SHARE = 0.08  # expected share of the free space under furniture
ROOM_WIDTHS = (3.2, 5.2)


@dataclass(frozen=True)
class OfficeLayout:
    """The drawn dimensions and choices of one office floor; its length is searched later."""

    seed: int
    layout: str
    wall: float
    wall_height: float
    corridor_width: float
    room_depth: float
    open_plan_depth: float
    facade_room_depth: float
    core_width: float
    core_spacing: float
    lobby_width: float
    bay_length: float
    bands: int
    ends: tuple[bool, bool]
    south_open_plan: bool
    floor: int
    places: int


def sample_layout(config: ProceduralConfig, rng: np.random.Generator) -> OfficeLayout:
    target = config.target_area_m2
    small = target < 600
    return OfficeLayout(
        seed=int(rng.integers(2**31)),
        layout="grid",
        wall=float(rng.choice([0.15, 0.2, 0.25])),
        wall_height=config.wall_height,
        corridor_width=snap(rng.uniform(1.8, 2.0) if small else rng.uniform(1.8, 2.4)),
        room_depth=snap(rng.uniform(3.6, 4.4) if small else rng.uniform(4.0, 5.5)),
        open_plan_depth=snap(rng.uniform(6.0, 7.5) if small else rng.uniform(8.0, 13.0)),
        facade_room_depth=snap(rng.uniform(3.2, 4.2)),
        core_width=snap(rng.uniform(4.5, 5.5) if small else rng.uniform(6.5, 9.5)),
        core_spacing=float(rng.uniform(30.0, 45.0)),
        lobby_width=snap(rng.uniform(3.0, 3.6)),
        bay_length=float(
            rng.uniform(7.0, 9.0)
            if small
            else rng.uniform(9.0, 14.0)
            if target < 1500
            else rng.uniform(13.0, 22.0)
        ),
        bands=int(np.clip(round(math.sqrt(target / 800.0) + rng.uniform(-0.3, 0.3)), 1, 4)),
        ends=(False, True) if small else (bool(rng.random() < 0.8), bool(rng.random() < 0.8)),
        south_open_plan=not small,
        floor=int(rng.integers(1, 9)),
        places=config.place_count,
    )


def length_bounds(lay: OfficeLayout) -> tuple[float, float, float]:
    """(shortest, first guess, longest) floor length."""
    shortest = lay.core_width + lay.lobby_width + sum(lay.ends) * lay.corridor_width + 1.0
    guess = lay.places * 62.0 / (lay.bands * 2 * lay.open_plan_depth + lay.bands * 4 * lay.corridor_width)
    return shortest, max(shortest, guess), 900.0


def build_structure(lay: OfficeLayout, length: float) -> PlanBuilder:
    """Open-plan zones, corridors, core bands and rooms of an office floor ``length`` long."""
    b = PlanBuilder(lay.wall, lay.wall_height)
    length = snap(length)
    t, cw, opd = lay.wall, lay.corridor_width, lay.open_plan_depth
    band_depth = 2 * lay.room_depth + t
    slots: list[RoomSlot] = []
    y = 0.0
    zones: list[tuple[float, float]] = []
    for k in range(lay.bands + 1):
        zones.append((y, snap(y + opd)))
        if k == lay.bands:
            break
        low = make_box(0.0, y + opd + t, length, y + opd + t + cw)
        high = make_box(0.0, low[3] + band_depth, length, low[3] + band_depth + cw)
        low_index = b.add_region(f"Corridor {letter(2 * k)}", "corridor", low)
        b.add_region(f"Corridor {letter(2 * k + 1)}", "corridor", high)
        slots += _core_band(b, lay, length, k, (low, high), low_index)
        y = snap(high[3] + t)
    reception_bay = _reception_bay(lay, length)
    for k, (y0, y1) in enumerate(zones):
        slots += _open_plan_zone(b, lay, length, k, (y0, y1), reception_bay if k == 0 else None)
    _assign_rooms(b, lay, slots)
    return b


def _bays(lay: OfficeLayout, length: float) -> list[tuple[float, float]]:
    """x spans of the open-plan bays, partition walls between them."""
    count = max(1, int(round(length / lay.bay_length)))
    width = (length - (count - 1) * lay.wall) / count
    return [(snap(i * (width + lay.wall)), snap(i * (width + lay.wall) + width)) for i in range(count)]


def _reception_bay(lay: OfficeLayout, length: float) -> int:
    centres = [abs((a + c) / 2 - length / 2) for a, c in _bays(lay, length)]
    return int(np.argmin(centres))


def _core_band(
    b: PlanBuilder, lay: OfficeLayout, length: float, k: int, corridors: tuple[Box, Box], low_index: int
) -> list[RoomSlot]:
    """End links, cores with lift lobbies, and two rows of rooms between two corridors (south, north)."""
    low, high = corridors
    t, cw, rd = lay.wall, lay.corridor_width, lay.room_depth
    rng = np.random.default_rng([lay.seed, 10 + k])
    breaks: list[tuple[float, float]] = []
    if lay.ends[0]:
        b.add_region(
            f"Link {letter(2 * k)}{letter(2 * k + 1)} West", "corridor", make_box(0.0, low[1], cw, high[3])
        )
        breaks.append((0.0, cw))
    if lay.ends[1]:
        b.add_region(
            f"Link {letter(2 * k)}{letter(2 * k + 1)} East",
            "corridor",
            make_box(length - cw, low[1], length, high[3]),
        )
        breaks.append((length - cw, length))
    cores = max(1, int(round(length / lay.core_spacing)))
    for i in range(cores):
        centre = snap(length * (i + 0.5) / cores + (0.5 if k % 2 else -0.5) * lay.lobby_width)
        core = make_box(
            centre - lay.core_width / 2 + lay.lobby_width / 2,
            low[3],
            centre + lay.core_width / 2 + lay.lobby_width / 2,
            high[1],
        )
        lobby = make_box(core[0] - lay.lobby_width, low[1], core[0], high[3])
        _core(b, core, lobby, low_index)
        breaks.append((lobby[0], core[2]))
    breaks.sort()
    slots, start = [], 0.0
    for i, (a, c) in enumerate([*breaks, (length, length)]):
        if a - start > 0:
            segment = 1000 * (k + 1) + 10 * i
            slots += room_row(start + t, a - t, low[3], rd, "S", t, rng, ROOM_WIDTHS, segment)
            slots += room_row(start + t, a - t, high[1], rd, "N", t, rng, ROOM_WIDTHS, segment + 1)
        start = c
    return slots


def _core(b: PlanBuilder, core: Box, lobby: Box, corridor: int) -> None:
    """A solid core (lifts, stairs, risers) and the lift lobby in front of its west face."""
    index = b.add_region("Lift Lobby", "lobby", lobby)
    cy = box_center(core)[1]
    for dy in (-1.6, 0.0, 1.6):
        if core[1] + 0.8 < cy + dy < core[3] - 0.8:
            b.wall_door((core[0], cy + dy), math.pi, 1.1)
    b.add_place(
        "Lifts", "lifts", (lobby[0] + 0.5 * box_size(lobby)[0], cy), index, repeatable=True, search=lobby
    )
    cx = box_center(core)[0]
    b.wall_door((cx, core[1]), -math.pi / 2, 1.0)
    b.wall_door((cx, core[3]), math.pi / 2, 1.0)
    b.add_place(
        "Stairs",
        "stairs",
        (cx, core[1] - 1.0),
        corridor,
        repeatable=True,
        search=make_box(cx - 3.0, core[1] - 3.0, cx + 3.0, core[1]),
    )


def _open_plan_zone(
    b: PlanBuilder, lay: OfficeLayout, length: float, k: int, span: tuple[float, float], reception: int | None
) -> list[RoomSlot]:
    """The bays of one open-plan zone: openings to the corridors beside it, doors between neighbours, and a
    row of rooms along the facade for the outermost zones."""
    y0, y1 = span
    below, above = k > 0, k < lay.bands
    facade = None if (below and above) or y1 - y0 < 9.0 else ("S" if not below else "N")
    rng = np.random.default_rng([lay.seed, 20 + k])
    bays = _bays(lay, length)
    if k == 0 and (not lay.south_open_plan or len(bays) < 3):
        return _small_reception_zone(b, lay, length, (y0, y1), rng)
    slots: list[RoomSlot] = []
    for i, (x0, x1) in enumerate(bays):
        box = make_box(x0, y0, x1, y1)
        if i == reception:
            _reception(b, box)
            continue
        if facade:
            rooms, box = _facade_rooms(lay, box, facade, rng, 100 * (k + 1) + i)
            slots += rooms
        index = b.add_region("Open Plan", "open_plan", box)
        grid = desk_grid(box)
        b.add_place("Open Plan", "named", grid.goal, index, repeatable=True, search=box, names_region=True)
        b.hint("desks", box)
        for side in ("N",) * above + ("S",) * below:
            for x in grid.openings:
                b.open_door(box, side, x, 2.0)
        if i + 1 < len(bays) and i + 1 != reception and rng.random() < 0.6:
            b.open_door(box, "E", box_center(box)[1], 1.4)
    return slots


def _facade_rooms(
    lay: OfficeLayout, bay: Box, facade: str, rng: np.random.Generator, segment: int
) -> tuple[list[RoomSlot], Box]:
    """A row of rooms along the facade wall (``facade`` "S" or "N") of a bay; returns them and the open
    rest."""
    t, depth = lay.wall, lay.facade_room_depth
    x0, y0, x1, y1 = bay
    if facade == "S":
        face = y0 + depth + t
        return room_row(x0, x1, face, depth, "N", t, rng, ROOM_WIDTHS, segment), make_box(x0, face, x1, y1)
    face = y1 - depth - t
    return room_row(x0, x1, face, depth, "S", t, rng, ROOM_WIDTHS, segment), make_box(x0, y0, x1, face)


@dataclass(frozen=True)
class DeskGrid:
    """Desk clusters of an open-plan bay: cluster centres, the goal (where one cluster is left out for a
    breakout space) and the x of the aisles that the bay's openings lead into."""

    centres: tuple[tuple[float, float], ...]
    goal: tuple[float, float]
    openings: tuple[float, ...]


DESK_CLUSTER = (2.8, 1.6)  # four desks, metres along x and y
DESK_AISLE = 1.4


def desk_grid(bay: Box) -> DeskGrid:
    """Clusters on a grid with 1.4 m aisles, kept 1.2 m from the walls, centred in the bay."""
    x0, y0, x1, y1 = shrink(bay, 1.2)
    (w, h), a = DESK_CLUSTER, DESK_AISLE
    nx, ny = max(0, int((x1 - x0 + a) / (w + a))), max(0, int((y1 - y0 + a) / (h + a)))
    ox = x0 + (x1 - x0 - (nx * (w + a) - a)) / 2 + w / 2
    oy = y0 + (y1 - y0 - (ny * (h + a) - a)) / 2 + h / 2
    centres = [(ox + i * (w + a), oy + j * (h + a)) for i in range(nx) for j in range(ny)]
    centre = box_center(bay)
    if not centres:
        return DeskGrid((), centre, (centre[0],))
    goal = min(centres, key=lambda c: math.hypot(c[0] - centre[0], c[1] - centre[1]))
    aisles = [ox + i * (w + a) - (w + a) / 2 for i in range(1, nx)] or [centre[0]]
    wanted = (0.25, 0.75) if bay[2] - bay[0] >= 14.0 else (0.5,)
    openings = sorted({min(aisles, key=lambda x: abs(x - bay[0] - f * (bay[2] - bay[0]))) for f in wanted})
    return DeskGrid(tuple(c for c in centres if c != goal), goal, tuple(openings))


def _small_reception_zone(
    b: PlanBuilder, lay: OfficeLayout, length: float, span: tuple[float, float], rng: np.random.Generator
) -> list[RoomSlot]:
    """On a short floor the south zone is a reception about 8 m wide between rows of rooms (at most 6 m deep:
    plant rooms fill the rest)."""
    t, (y0, y1) = lay.wall, span
    width = min(9.0, length / 2)
    x0 = snap((length - width) / 2)
    _reception(b, make_box(x0, y0, x0 + width, y1))
    depth = min(6.0, y1 - y0)
    west = room_row(0.0, x0 - t, y1 + t, depth, "N", t, rng, ROOM_WIDTHS, 100)
    return west + room_row(x0 + width + t, length, y1 + t, depth, "N", t, rng, ROOM_WIDTHS, 101)


def _reception(b: PlanBuilder, box: Box) -> None:
    """The reception lobby: entrance in the south facade, two openings onto the corridor."""
    index = b.add_region("Reception", "lobby", box)
    width, depth = box_size(box)
    cx = box_center(box)[0]
    b.wall_door((cx, box[1]), math.pi / 2, 2.4)
    for f in (0.25, 0.75):
        b.open_door(box, "N", box[0] + f * width, 2.4)
    b.add_place("Main Exit", "exit", (cx, box[1] + 1.5), index, search=box)
    b.add_place("Reception", "reception", reception_desk(box)[0:2], index, search=box)
    b.hint("reception", box)


def reception_desk(box: Box) -> tuple[float, float, float, float]:
    """(goal x, goal y, desk x, desk y): the desk faces the entrance, east of the door."""
    width, depth = box_size(box)
    desk = (box[0] + 0.65 * width, box[1] + 0.5 * depth)
    return (desk[0], desk[1] - 1.5, *desk)


def _assign_rooms(b: PlanBuilder, lay: OfficeLayout, slots: list[RoomSlot]) -> None:
    """Open the rooms that are places (meeting rooms, kitchens, toilets, services, some offices)."""
    rng = np.random.default_rng([lay.seed, 3])
    wanted = max(0, lay.places - len(b.requests) + 2)
    centres = np.array([box_center(s.box) for s in slots])
    picks = set(spread_picks(centres, wanted, rng, np.array([r.position for r in b.requests])))
    counts = {
        "meeting": round(0.45 * wanted),
        "toilets": max(1, round(0.12 * wanted)),
        "kitchen": max(1, round(0.08 * wanted)),
        "service": round(0.15 * wanted),
    }
    counts["office"] = max(0, wanted - sum(counts.values()))
    program = iter(spread_mix(counts, rng))
    trees = NameDeck(OFFICE_TREES, rng, "Meeting Room")
    services = NameDeck(tuple(s for s in OFFICE_SERVICES if s != "Kitchen"), rng, "Project Room")
    closed = np.random.default_rng([lay.seed, 4])
    for i, slot in enumerate(slots):
        item = next(program, "office") if i in picks else None
        if item == "meeting":
            name = trees.draw()
            b.open_place_room(
                slot,
                name if name.startswith("Meeting") else f"Meeting Room {name}",
                "meeting",
                "meeting",
                1.0,
            )
        elif item == "toilets":
            b.open_place_room(slot, "Toilets", "toilets", "room", 1.0, repeatable=True)
        elif item == "kitchen":
            b.open_place_room(slot, "Kitchen", "named", "room", 1.2, repeatable=True)
            b.hint("kitchen", slot.box, slot.side)
        elif item == "service":
            b.open_place_room(slot, services.draw(), "named", "room", 1.2)
        elif item == "office":
            b.open_place_room(slot, room_number(lay.floor, i + 1), "office", "room", 1.0)
        else:
            b.close_room(slot, 0.9, float(closed.random()))


def furnish(b: PlanBuilder, lay: OfficeLayout, rng: np.random.Generator) -> None:
    """Desk clusters in the open plan, the reception counter, benches and planters."""
    for box, _ in b.hinted("desks"):
        _desks(b, box, rng)
    for box, _ in b.hinted("reception"):
        _furnish_reception(b, box)
    for box, side in b.hinted("kitchen"):
        x0, y0, x1, y1 = shrink(box, 1.2)
        if x1 - x0 >= 1.0 and y1 - y0 >= 0.6:
            b.add_rect_obstacle(
                "counter", ((x0 + x1) / 2, y1 - 0.3 if side == "S" else y0 + 0.3), (x1 - x0, 0.6)
            )


def _desks(b: PlanBuilder, bay: Box, rng: np.random.Generator) -> None:
    """Clusters of four desks on the bay's grid; now and then a planter instead."""
    for centre in desk_grid(bay).centres:
        if rng.random() < 0.1:
            b.add_round_obstacle("planter", centre, 0.45)
        else:
            b.add_rect_obstacle("clutter", centre, DESK_CLUSTER, height=0.75)


def _furnish_reception(b: PlanBuilder, box: Box) -> None:
    x0, y0, x1, y1 = box
    _, _, dx, dy = reception_desk(box)
    b.add_rect_obstacle("counter", (dx, dy), (3.0, 0.8))
    for fy in (0.35, 0.65):
        b.add_rect_obstacle("bench", (x0 + 2.0, y0 + fy * (y1 - y0)), (0.5, 1.8))
    for corner in ((x0 + 1.7, y0 + 1.7), (x1 - 1.7, y0 + 1.7), (x1 - 1.7, y1 - 1.7), (x0 + 1.7, y1 - 1.7)):
        b.add_round_obstacle("planter", corner, 0.45)
