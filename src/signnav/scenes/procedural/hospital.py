"""Hospitals: long corridors in a ladder (or a ring), rooms and departments off them, an entrance lobby.

Seen from above (x east along the corridors, y north)::

    [rooms][rooms][stair][rooms][rooms]           outer row (mostly closed rooms)
    ============ Corridor B ==============
    [rooms] || [dept ] [lift] || [rooms]           middle zone: two rows back to back,
    [rooms] || [rooms] [ward] || [rooms]           cross corridors (||) between the corridors
    ============ Corridor A ==============
    [rooms][pharm][  LOBBY  ][cafe][rooms]         the lobby opens on Corridor A; entrance on the south

A ladder has several parallel corridors and cross corridors every 14-22 m; a ring has two corridors joined
only at their ends (and once in the middle when long) around a deep core with a closed courtyard. Corridors
may run on past the end cross corridors to fire exits, and stair stubs leave the outer corridors: dead ends.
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
    merge_boxes,
    room_row,
    shrink,
    snap,
    spread_mix,
    spread_picks,
)
from signnav.scenes.procedural.builder import PlanBuilder
from signnav.scenes.procedural.config import ProceduralConfig
from signnav.scenes.procedural.names import HOSPITAL_DEPARTMENTS, NameDeck, letter, room_number, ward_name

OBSTACLE_SHARE = 0.01  # expected share of the free space under furniture
ROOM_WIDTHS = (3.4, 4.4)


@dataclass(frozen=True)
class HospitalLayout:
    """The drawn dimensions and choices of one hospital; the corridor length is searched later."""

    seed: int
    layout: str
    wall: float
    wall_height: float
    corridor_width: float
    room_depth: float
    corridors: int
    cross_spacing: float
    courtyard_depth: float
    lobby_size: tuple[float, float]
    floor: int
    places: int
    lifts: int
    dead_end_chance: float


def sample_layout(config: ProceduralConfig, rng: np.random.Generator) -> HospitalLayout:
    target = config.target_area_m2
    layout = config.layout
    if layout == "auto":
        layout = "ring" if 700 <= target <= 2500 and rng.random() < 0.4 else "ladder"
    corridors = 2 if layout == "ring" else int(np.clip(int(1.5 + target / 2000 + rng.random()), 2, 7))
    scale = math.sqrt(target / 1000.0)
    return HospitalLayout(
        seed=int(rng.integers(2**31)),
        layout=layout,
        wall=float(rng.choice([0.15, 0.2, 0.25, 0.3])),
        wall_height=config.wall_height,
        corridor_width=snap(rng.uniform(2.2, 2.5) if target < 600 else rng.uniform(2.2, 3.0)),
        room_depth=snap(rng.uniform(3.6, 4.2) if target < 600 else rng.uniform(4.6, 6.0)),
        corridors=corridors,
        cross_spacing=float(rng.uniform(14.0, 22.0)),
        courtyard_depth=snap(rng.uniform(6.0, 12.0)),
        lobby_size=(
            snap(np.clip(13.0 * scale * rng.uniform(0.85, 1.15), 7.0, 32.0)),
            snap(np.clip(9.0 * scale * rng.uniform(0.85, 1.15), 6.0, 20.0)),
        ),
        dead_end_chance=0.35 * min(1.0, target / 1500.0),
        floor=int(rng.integers(1, 6)),
        places=config.place_count,
        lifts=max(1, int(round(target / 2500))),
    )


def length_bounds(lay: HospitalLayout) -> tuple[float, float, float]:
    """(shortest, first guess, longest) corridor length."""
    shortest = lay.lobby_size[0] + 2 * ROOM_WIDTHS[0] + 2 * lay.corridor_width
    guess = lay.places * 62.0 / (lay.corridors * 9.0)
    return shortest, max(shortest, guess), 900.0


def _zone_depth(lay: HospitalLayout) -> float:
    rows = 2 * lay.room_depth + 3 * lay.wall
    return rows + lay.courtyard_depth + lay.wall if lay.layout == "ring" else rows


def build_structure(lay: HospitalLayout, length: float) -> PlanBuilder:
    """Corridors, cross corridors, lobby, stubs and every room of a hospital whose corridors are
    ``length``."""
    b = PlanBuilder(lay.wall, lay.wall_height)
    length = snap(length)
    cw = lay.corridor_width
    pitch = cw + _zone_depth(lay)
    ys = [snap(k * pitch) for k in range(lay.corridors)]
    ends = _corridor_ends(lay, length)
    for k, y in enumerate(ys):
        b.add_region(f"Corridor {letter(k)}", "corridor", make_box(ends[k][0], y, ends[k][1], y + cw))
    slots: list[RoomSlot] = []
    for k in range(lay.corridors - 1):
        slots += _middle_zone(b, lay, length, k, ys[k], ys[k + 1])
    lobby = _lobby(b, lay, length)
    slots += _outer_row(b, lay, ends[0], 0.0, "N", lobby, tag=1)
    slots += _outer_row(b, lay, ends[-1], ys[-1] + cw, "S", None, tag=2)
    _corridor_end_exits(b, lay, ends, ys, length)
    _assign_rooms(b, lay, slots, lobby)
    return b


def _corridor_ends(lay: HospitalLayout, length: float) -> list[tuple[float, float]]:
    """(x start, x end) of each corridor: some run on past the end cross corridors (dead ends)."""
    rng = np.random.default_rng([lay.seed, 1])
    ends = []
    for _ in range(lay.corridors):
        west = snap(rng.uniform(4.0, 9.0)) if rng.random() < lay.dead_end_chance else 0.0
        east = snap(rng.uniform(4.0, 9.0)) if rng.random() < lay.dead_end_chance else 0.0
        ends.append((-west, length + east))
    return ends


def _middle_zone(
    b: PlanBuilder, lay: HospitalLayout, length: float, k: int, y_low: float, y_high: float
) -> list[RoomSlot]:
    """Cross corridors between corridor k and k+1, and the two rows of rooms between them."""
    cw, t, rd = lay.corridor_width, lay.wall, lay.room_depth
    rng = np.random.default_rng([lay.seed, 100 + k])
    xs = [0.0, length - cw]
    interior = max(0, int(round(length / lay.cross_spacing)) - 1)
    if lay.layout == "ring":
        interior = 1 if length > 60 else 0
    for i in range(interior):
        keep = lay.layout == "ring" or (i + k) % 2 == 0 or rng.random() < 0.5
        x = snap(length * (i + 1) / (interior + 1) - cw / 2 + rng.uniform(-2.0, 2.0))
        if keep:
            xs.append(x)
    xs.sort()
    for i, x in enumerate(xs):
        b.add_region(
            f"Corridor {letter(k)}{letter(k + 1)}{i + 1}", "corridor", make_box(x, y_low, x + cw, y_high + cw)
        )
    slots = []
    for i, (xa, xb) in enumerate(zip(xs[:-1], xs[1:], strict=True)):
        start, end, segment = xa + cw + t, xb - t, 1000 * (k + 1) + 10 * i
        slots += room_row(start, end, y_low + cw, rd, "S", t, rng, ROOM_WIDTHS, segment)
        slots += room_row(start, end, y_high, rd, "N", t, rng, ROOM_WIDTHS, segment + 1)
    return slots


def _lobby(b: PlanBuilder, lay: HospitalLayout, length: float) -> Box:
    """The main hall south of Corridor A: two wide openings onto the corridor, the entrance on its south."""
    rng = np.random.default_rng([lay.seed, 2])
    t, rd = lay.wall, lay.room_depth
    width, depth = lay.lobby_size
    depth = max(depth, rd + 1.5)
    x0 = snap(
        np.clip(
            length * rng.uniform(0.3, 0.6) - width / 2,
            ROOM_WIDTHS[1] + 1,
            length - width - ROOM_WIDTHS[1] - 1,
        )
    )
    lobby = make_box(x0, -t - depth, x0 + width, -t)
    index = b.add_region("Main Hall", "lobby", lobby)
    openings = [0.5] if width < 11 else [0.25, 0.75]
    for f in openings:
        b.open_door(lobby, "N", x0 + f * width, 3.0)
    b.wall_door((x0 + width / 2, lobby[1]), math.pi / 2, 2.4)
    b.add_place("Main Exit", "exit", (x0 + width / 2, lobby[1] + 1.5), index, search=lobby)
    desk = _reception_desk(lobby)
    b.add_place("Reception", "reception", (desk[0], desk[1] - 1.5), index, search=lobby)
    b.hint("lobby", lobby)
    return lobby


def _reception_desk(lobby: Box) -> tuple[float, float]:
    """Centre of the reception counter: facing the entrance, a third of the way across the lobby."""
    width, depth = box_size(lobby)
    return (lobby[0] + max(0.3 * width, 3.2), lobby[1] + max(0.55 * depth, 4.6))


def _outer_row(
    b: PlanBuilder,
    lay: HospitalLayout,
    ends: tuple[float, float],
    face: float,
    side: str,
    lobby: Box | None,
    tag: int,
) -> list[RoomSlot]:
    """Rooms along the outside of an outer corridor, broken by the lobby and by stair stubs."""
    rng = np.random.default_rng([lay.seed, 10 + tag])
    cw, t, rd = lay.corridor_width, lay.wall, lay.room_depth
    breaks = [] if lobby is None else [(lobby[0] - t, lobby[2] + t)]
    for _ in range(int(np.clip((ends[1] - ends[0]) / 30, 0, 2))):
        x = snap(ends[0] + (ends[1] - ends[0]) * rng.uniform(0.1, 0.9))
        if all(x + cw + 12 < a or x - 12 > c for a, c in breaks) and ends[0] + 4 < x < ends[1] - cw - 4:
            breaks.append((x - t, x + cw + t))
            _stair_stub(b, lay, x, face, side)
    breaks.sort()
    slots, start = [], ends[0]
    for i, (a, c) in enumerate([*breaks, (ends[1], ends[1])]):
        slots += room_row(start, a, face, rd, side, t, rng, ROOM_WIDTHS, 10 * tag + i)
        start = c
    return slots


def _stair_stub(b: PlanBuilder, lay: HospitalLayout, x: float, face: float, side: str) -> None:
    """A short dead-end corridor through an outer row to a stair door."""
    cw, t, rd = lay.corridor_width, lay.wall, lay.room_depth
    far = face - t - rd if side == "N" else face + t + rd
    stub = make_box(x, face, x + cw, far)
    index = b.add_region("Stair Corridor", "corridor", stub)
    inward = math.pi / 2 if side == "N" else -math.pi / 2
    b.wall_door((x + cw / 2, far), inward, 1.2)
    end = far + 1.2 if side == "N" else far - 1.2
    b.add_place("Stairs", "stairs", (x + cw / 2, end), index, repeatable=True, search=stub)


def _corridor_end_exits(b: PlanBuilder, lay: HospitalLayout, ends: list, ys: list, length: float) -> None:
    """Fire exits at the corridors that run on past the end cross corridors."""
    cw = lay.corridor_width
    for k, (x0, x1) in enumerate(ends):
        y = ys[k] + cw / 2
        if x0 < 0:
            b.wall_door((x0, y), 0.0, 1.6)
            b.add_place("Fire Exit", "exit", (x0 + 1.2, y), k, repeatable=True)
        if x1 > length:
            b.wall_door((x1, y), math.pi, 1.6)
            b.add_place("Fire Exit", "exit", (x1 - 1.2, y), k, repeatable=True)


def _assign_rooms(b: PlanBuilder, lay: HospitalLayout, slots: list[RoomSlot], lobby: Box) -> None:
    """Open the rooms that are places (departments, wards, toilets, some numbered rooms); close the rest."""
    rng = np.random.default_rng([lay.seed, 3])
    numbers = {id(s): i + 1 for i, s in enumerate(sorted(slots, key=lambda s: (s.box[1], s.box[0])))}
    taken: set[int] = set()
    _lobby_flanks(b, lay, slots, lobby, taken)
    _lift_lobbies(b, lay, slots, taken)
    free = [i for i in range(len(slots)) if i not in taken]
    wanted = max(0, lay.places - len(b.requests) + (1 if lay.places < 20 else 2))
    centres = np.array([box_center(slots[i].box) for i in free])
    picks = spread_picks(centres, wanted, rng, np.array([r.position for r in b.requests]))
    program = _program(wanted, rng)
    departments = NameDeck(tuple(d for d in HOSPITAL_DEPARTMENTS if d != "Pharmacy"), rng, "Clinic", lead=5)
    wards = 0
    for pick, item in zip(picks, program, strict=False):
        i = free[pick]
        if i in taken:
            continue
        group = [i]
        if (
            item == "department"
            and lay.places >= 12
            and i + 1 < len(slots)
            and i + 1 not in taken
            and slots[i + 1].segment == slots[i].segment
        ):
            group.append(i + 1)
        taken.update(group)
        slot = RoomSlot(merge_boxes([slots[j].box for j in group]), slots[i].side, slots[i].segment)
        if item == "department":
            b.open_place_room(slot, departments.draw(), "department", "room", 1.8)
            b.hint("waiting", slot.box, slot.side)
        elif item == "ward":
            b.open_place_room(slot, ward_name(lay.floor, wards), "ward", "ward", 1.8)
            wards += 1
        elif item == "toilets":
            b.open_place_room(slot, "Toilets", "toilets", "room", 1.0, repeatable=True)
        else:
            b.open_place_room(slot, room_number(lay.floor, numbers[id(slots[i])]), "room", "room", 1.2)
    closed = np.random.default_rng([lay.seed, 4])
    for i, slot in enumerate(slots):
        if i not in taken:
            b.close_room(slot, 1.2, float(closed.random()))


def _program(wanted: int, rng: np.random.Generator) -> list[str]:
    """What the open rooms are: a third departments, some wards, toilets, rooms; each kind spread out."""
    departments = int(round(0.35 * wanted))
    wards = int(round(0.15 * wanted))
    toilets = max(1, int(round(0.1 * wanted)))
    rooms = max(0, wanted - departments - wards - toilets)
    return spread_mix({"department": departments, "ward": wards, "toilets": toilets, "room": rooms}, rng)


def _lobby_flanks(
    b: PlanBuilder, lay: HospitalLayout, slots: list[RoomSlot], lobby: Box, taken: set[int]
) -> None:
    """The rooms either side of the lobby: a cafe that opens on the lobby and the corridor, a pharmacy."""
    t = lay.wall
    for i, slot in enumerate(slots):
        if slot.side != "N" or slot.box[3] > 0:
            continue
        centre_y = (slot.box[1] + slot.box[3]) / 2
        if abs(slot.box[0] - (lobby[2] + t)) < 0.02:
            index = b.open_room(slot, "Cafe", "room", 1.6)
            b.open_door(slot.box, "W", centre_y, 1.4)
            b.add_place("Cafe", "cafe", box_center(slot.box), index, search=slot.box, names_region=True)
            taken.add(i)
        elif abs(slot.box[2] - (lobby[0] - t)) < 0.02 and lay.places >= 12:
            b.add_region("Pharmacy", "room", slot.box)
            b.open_door(slot.box, "E", centre_y, 1.4)
            b.add_place(
                "Pharmacy",
                "department",
                box_center(slot.box),
                len(b.regions) - 1,
                search=slot.box,
                names_region=True,
            )
            taken.add(i)


def _lift_lobbies(b: PlanBuilder, lay: HospitalLayout, slots: list[RoomSlot], taken: set[int]) -> None:
    """Alcoves open along their whole width onto a corridor, with lift doors in their back wall."""
    inner = [i for i, s in enumerate(slots) if s.segment >= 1000 and i not in taken] or [
        i for i in range(len(slots)) if i not in taken
    ]
    xs = np.array([box_center(slots[i].box)[0] for i in inner])
    if not len(xs):
        return
    span = (xs.min(), xs.max())
    for n in range(lay.lifts):
        goal_x = span[0] + (span[1] - span[0]) * (n + 0.5) / lay.lifts
        i = inner[int(np.argmin(np.abs(xs - goal_x)))]
        if i in taken:
            continue
        taken.add(i)
        slot = slots[i]
        index = b.add_region("Lift Lobby", "lobby", slot.box)
        width = box_size(slot.box)[0] - 0.6
        b.open_door(slot.box, slot.side, box_center(slot.box)[0], width)
        back_y, inward = (slot.box[3], -math.pi / 2) if slot.side == "S" else (slot.box[1], math.pi / 2)
        for f in (0.3, 0.7):
            b.wall_door((slot.box[0] + f * box_size(slot.box)[0], back_y), inward, 1.1)
        b.add_place("Lifts", "lifts", box_center(slot.box), index, repeatable=True, search=slot.box)


def furnish(b: PlanBuilder, lay: HospitalLayout, rng: np.random.Generator) -> None:
    """Reception counter, benches, planters and pillars in the lobby; benches in department waiting rooms."""
    for lobby, _ in b.hinted("lobby"):
        _furnish_lobby(b, lobby, rng)
    for room, side in b.hinted("waiting"):
        _bench_row_along_back(b, room, side)


def _furnish_lobby(b: PlanBuilder, lobby: Box, rng: np.random.Generator) -> None:
    x0, y0, x1, y1 = lobby
    width, depth = box_size(lobby)
    b.add_rect_obstacle("counter", _reception_desk(lobby), (min(3.6, width - 6.0), 0.8))
    if width >= 12 and depth >= 9:
        for fx in (0.4, 0.6, 0.8):
            for fy in (0.35, 0.65):
                b.add_rect_obstacle("pillar", (x0 + fx * width, y0 + fy * depth), (0.6, 0.6))
    for row in range(int((depth - 2.4) / 1.7)):
        y = y0 + 1.5 + row * 1.7
        b.add_rect_obstacle("bench", (x0 + width * rng.uniform(0.55, 0.75), y), (2.0, 0.5))
    for cx, cy_ in ((x0 + 1.7, y0 + 1.7), (x1 - 1.7, y0 + 1.7), (x1 - 1.7, y1 - 1.7), (x0 + 1.7, y1 - 1.7)):
        b.add_round_obstacle("planter", (cx, cy_), 0.45)


def _bench_row_along_back(b: PlanBuilder, room: Box, side: str) -> None:
    """A row of benches 1.2 m in front of the wall opposite the door."""
    x0, y0, x1, y1 = shrink(room, 1.2)
    if x1 - x0 < 2.0 or y1 - y0 < 0.5:
        return
    y = y1 - 0.25 if side == "S" else y0 + 0.25
    for k in range(int((x1 - x0 + 1.2) / 3.2)):
        b.add_rect_obstacle("bench", (x0 + 1.0 + k * 3.2, y), (2.0, 0.5))
