"""Kind-appropriate looks for procedural buildings, sampled so that two buildings of one kind differ."""

from __future__ import annotations

import numpy as np

from signnav.scenes.floorplan import Style

RGB = tuple[float, float, float]

# Each palette entry is a base colour; a sample jitters it a little so that no two buildings are identical.
_WALLS: dict[str, list[RGB]] = {
    "hospital": [(0.93, 0.93, 0.90), (0.90, 0.93, 0.94), (0.94, 0.92, 0.86), (0.90, 0.94, 0.90)],
    "airport": [(0.90, 0.90, 0.90), (0.82, 0.84, 0.86), (0.93, 0.91, 0.87), (0.78, 0.80, 0.82)],
    "office": [(0.92, 0.92, 0.92), (0.88, 0.86, 0.82), (0.80, 0.82, 0.84), (0.95, 0.94, 0.90)],
}
_ACCENTS: dict[str, list[RGB]] = {
    "hospital": [
        (0.20, 0.55, 0.75),
        (0.30, 0.65, 0.45),
        (0.85, 0.55, 0.25),
        (0.55, 0.40, 0.70),
        (0.80, 0.35, 0.40),
    ],
    "airport": [
        (0.05, 0.30, 0.60),
        (0.90, 0.70, 0.10),
        (0.75, 0.15, 0.20),
        (0.10, 0.55, 0.50),
        (0.20, 0.20, 0.25),
    ],
    "office": [
        (0.20, 0.45, 0.35),
        (0.70, 0.25, 0.20),
        (0.25, 0.30, 0.55),
        (0.85, 0.60, 0.15),
        (0.35, 0.35, 0.38),
    ],
}
_FLOORS: dict[str, list[tuple[str, RGB]]] = {
    "hospital": [
        ("tiles", (0.80, 0.80, 0.76)),
        ("tiles", (0.72, 0.78, 0.80)),
        ("terrazzo", (0.78, 0.76, 0.72)),
        ("terrazzo", (0.70, 0.72, 0.70)),
    ],
    "airport": [
        ("terrazzo", (0.75, 0.74, 0.72)),
        ("terrazzo", (0.60, 0.62, 0.65)),
        ("tiles", (0.82, 0.80, 0.76)),
        ("tiles", (0.45, 0.47, 0.50)),
    ],
    "office": [
        ("carpet", (0.35, 0.37, 0.40)),
        ("carpet", (0.30, 0.38, 0.48)),
        ("carpet", (0.42, 0.45, 0.38)),
        ("wood", (0.62, 0.47, 0.32)),
        ("wood", (0.75, 0.62, 0.45)),
    ],
}
_DOORS: dict[str, list[RGB]] = {
    "hospital": [(0.75, 0.75, 0.72), (0.62, 0.48, 0.32), (0.55, 0.70, 0.80)],
    "airport": [(0.55, 0.57, 0.60), (0.30, 0.32, 0.35), (0.80, 0.80, 0.78)],
    "office": [(0.62, 0.48, 0.32), (0.45, 0.33, 0.22), (0.85, 0.85, 0.83)],
}


def sample_style(kind: str, rng: np.random.Generator) -> Style:
    """A Style from the palettes of ``kind`` ("hospital", "airport" or "office"), colours jittered."""
    pattern, floor = _FLOORS[kind][int(rng.integers(len(_FLOORS[kind])))]
    return Style(
        wall_color=_jitter(_pick(_WALLS[kind], rng), rng, 0.03),
        accent_color=_jitter(_pick(_ACCENTS[kind], rng), rng, 0.08),
        floor_color=_jitter(floor, rng, 0.05),
        floor_pattern=pattern,
        ceiling_color=_jitter((0.95, 0.95, 0.94), rng, 0.02),
        door_color=_jitter(_pick(_DOORS[kind], rng), rng, 0.05),
        obstacle_color=_jitter((0.50, 0.50, 0.50), rng, 0.15),
    )


def _pick(colours: list[RGB], rng: np.random.Generator) -> RGB:
    return colours[int(rng.integers(len(colours)))]


def _jitter(colour: RGB, rng: np.random.Generator, amount: float) -> RGB:
    values = np.clip(np.asarray(colour) + rng.uniform(-amount, amount, size=3), 0.0, 1.0)
    return tuple(round(float(v), 3) for v in values)  # type: ignore[return-value]
