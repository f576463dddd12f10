"""The configuration of a procedural building."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

PROCEDURAL_KINDS: tuple[str, ...] = ("hospital", "airport", "office")
LAYOUTS: dict[str, tuple[str, ...]] = {
    "hospital": ("auto", "ladder", "ring"),
    "airport": ("auto", "piers"),
    "office": ("auto", "grid"),
}
MIN_AREA_M2, MAX_AREA_M2 = 300.0, 10000.0


@dataclass(frozen=True)
class ProceduralConfig:
    """What building to make; :func:`~signnav.scenes.procedural.generate_floor_plan` draws the rest."""

    kind: Literal["hospital", "airport", "office"]
    """Which kind of building: a hospital, an airport terminal or an office floor."""
    target_area_m2: float = 1000.0
    """Walkable floor area aimed at (``FloorPlan.floor_area_m2``), 300 to 10,000 m2; met within 15%."""
    name: str = ""
    """The scene id; empty means ``f"{kind}-procedural"``."""
    wall_height: float = 3.0
    """Height of walls and of the flat ceiling, metres (2.2 to 10)."""
    layout: str = "auto"
    """The floor's arrangement: hospital "ladder" or "ring", airport "piers", office "grid"; "auto" draws
    one."""
    area_per_place_m2: float = 62.0
    """Walkable area per named place asked for (20 to 400); at least 8 places are asked for."""
    furnish: bool = True
    """Put pillars, benches, counters, planters and desks in; False leaves the floor bare."""

    def __post_init__(self) -> None:
        if self.kind not in PROCEDURAL_KINDS:
            raise ValueError(f"ProceduralConfig.kind must be one of {PROCEDURAL_KINDS}, got {self.kind!r}")
        if not MIN_AREA_M2 <= self.target_area_m2 <= MAX_AREA_M2:
            raise ValueError(
                f"ProceduralConfig.target_area_m2 must be in [{MIN_AREA_M2:g}, {MAX_AREA_M2:g}], "
                f"got {self.target_area_m2}"
            )
        if not 2.2 <= self.wall_height <= 10.0:
            raise ValueError(f"ProceduralConfig.wall_height must be in [2.2, 10], got {self.wall_height}")
        if self.layout not in LAYOUTS[self.kind]:
            raise ValueError(
                f"ProceduralConfig.layout must be one of {LAYOUTS[self.kind]} for a {self.kind}, "
                f"got {self.layout!r}"
            )
        if not 20.0 <= self.area_per_place_m2 <= 400.0:
            raise ValueError(
                f"ProceduralConfig.area_per_place_m2 must be in [20, 400], got {self.area_per_place_m2}"
            )
        if not isinstance(self.name, str):
            raise ValueError(f"ProceduralConfig.name must be a string, got {self.name!r}")

    @property
    def scene_name(self) -> str:
        return self.name or f"{self.kind}-procedural"

    @property
    def place_count(self) -> int:
        """How many places to ask for."""
        return max(8, int(round(self.target_area_m2 / self.area_per_place_m2)))
