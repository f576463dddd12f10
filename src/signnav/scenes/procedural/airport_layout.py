"""An airport terminal's layout: the dimensions and choices drawn once per terminal, and the landside boxes
(halls and checkpoints) that follow from them; :mod:`signnav.scenes.procedural.airport` builds the terminal
for any concourse length. Metres, x east along the concourse, y north (airside up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from signnav.scenes.procedural.boxes import Box, make_box, snap
from signnav.scenes.procedural.config import ProceduralConfig


@dataclass(frozen=True)
class AirportLayout:
    """The drawn dimensions and choices of one terminal; the concourse length is searched later."""

    seed: int
    layout: str
    wall: float
    wall_height: float
    concourse_width: float
    gate_size: tuple[float, float]
    unit_scale: float
    pier_width: float
    piers: int
    pier_ratio: float
    hall_size: tuple[float, float]
    baggage_width: float
    band_depth: float
    checkpoint_width: float
    checkpoint_gap: float
    concourse_offset: float
    end_gate: bool
    landside_rooms: bool


def sample_layout(config: ProceduralConfig, rng: np.random.Generator) -> AirportLayout:
    target = config.target_area_m2
    scale = math.sqrt(target / 1000.0)
    concourse = snap(np.clip(3.5 + 5.5 * scale + rng.uniform(-1.0, 1.0), 8.0, 20.0))
    hall_area = 0.13 * target * rng.uniform(0.85, 1.15)
    hall_w = snap(math.sqrt(hall_area * 1.7))
    return AirportLayout(
        seed=int(rng.integers(2**31)),
        layout="piers",
        wall=float(rng.choice([0.2, 0.25, 0.3])),
        wall_height=config.wall_height,
        concourse_width=concourse,
        gate_size=(
            snap(np.clip(11.0 * scale, 6.0, 13.0) * rng.uniform(0.9, 1.1)),
            snap(np.clip(7.0 * scale, 5.0, 12.0) * rng.uniform(0.9, 1.1)),
        ),
        unit_scale=float(np.clip(scale, 0.65, 1.0)),
        pier_width=snap(np.clip(0.6 * concourse, 5.0, 14.0)),
        piers=int(np.clip(round(target / 3500 + rng.uniform(0.3, 1.0)), 1, 4)),
        pier_ratio=float(rng.uniform(0.35, 0.6)),
        hall_size=(hall_w, snap(max(5.0, hall_area / hall_w))),
        baggage_width=snap(max(6.0, hall_w * rng.uniform(0.35, 0.5))),
        band_depth=snap(np.clip(4.5 * scale, 4.0, 10.0) * rng.uniform(0.9, 1.1)),
        checkpoint_width=snap(np.clip(7.0 * scale, 3.0, 16.0)),
        checkpoint_gap=snap(np.clip(0.25 * hall_w, 2.5, 18.0)),
        concourse_offset=float(rng.uniform(0.2, 0.8)),
        end_gate=target >= 1500 and rng.random() < 0.7,
        landside_rooms=target >= 800,
    )


def length_bounds(lay: AirportLayout) -> tuple[float, float, float]:
    """(shortest, first guess, longest) concourse length: it must reach both checkpoints."""
    _, _, security, passport = landside_boxes(lay)
    shortest = passport[2] - security[0] + 2.0
    return shortest, shortest * 2.0, 1500.0


def landside_boxes(lay: AirportLayout) -> tuple[Box, Box, Box, Box]:
    """Departures hall, baggage claim, security and passport control, side by side under the concourse."""
    t = lay.wall
    hall_w, hall_d = lay.hall_size
    hall = make_box(0.0, 0.0, hall_w, hall_d)
    baggage = make_box(hall_w + t, 0.0, hall_w + t + lay.baggage_width, hall_d)
    band_y, join, half_gap = hall_d + t, hall_w + t / 2, lay.checkpoint_gap / 2
    west = max(hall[0] + 0.5, join - half_gap - lay.checkpoint_width)
    east = min(baggage[2] - 0.5, join + half_gap + max(3.0, 0.7 * lay.checkpoint_width))
    security = make_box(west, band_y, join - half_gap, band_y + lay.band_depth)
    passport = make_box(join + half_gap, band_y, east, band_y + lay.band_depth)
    return hall, baggage, security, passport
