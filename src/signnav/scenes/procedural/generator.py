"""The entry point: ``generate_floor_plan(config, rng) -> FloorPlan``, sized to the target area.

Each kind's module draws its layout once (dimensions, choices) and then builds the structure for any length of
its main axis (corridor length, concourse length). The length is searched so that the free space matches the
target area, furniture is put in, and, if the furniture took more floor than expected, the search runs again.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

import numpy as np

from signnav.scenes.floorplan import FloorPlan
from signnav.scenes.procedural import airport, hospital, office
from signnav.scenes.procedural.builder import PlanBuilder
from signnav.scenes.procedural.config import ProceduralConfig
from signnav.scenes.procedural.style import sample_style

GENERATORS: dict[str, ModuleType] = {"hospital": hospital, "airport": airport, "office": office}

_LENGTH_TOLERANCE = 0.01  # relative area error at which the length search stops
_AREA_TOLERANCE = 0.04  # relative walkable-area error at which no second furnishing pass is made


def generate_floor_plan(config: ProceduralConfig, rng: np.random.Generator) -> FloorPlan:
    """A procedural storey of ``config.kind`` with about ``config.target_area_m2`` of walkable floor.

    All randomness comes from ``rng``: the same seed gives the same plan (``to_dict()`` equal).
    """
    module = GENERATORS[config.kind]
    layout = module.sample_layout(config, rng)
    furnish_seed = int(rng.integers(2**63))
    style = sample_style(config.kind, rng)
    target = config.target_area_m2
    share = module.OBSTACLE_SHARE if config.furnish else 0.0
    best: tuple[float, PlanBuilder] | None = None
    for _ in range(3):
        length = fit_length(
            lambda length: module.build_structure(layout, length).free_area(),
            target / (1.0 - share),
            module.length_bounds(layout),
        )
        builder = module.build_structure(layout, length)
        builder.seal()
        if config.furnish:
            module.furnish(builder, layout, np.random.default_rng(furnish_seed))
        blocked = sum(o.polygon.area for o in builder.obstacles)
        error = abs((builder.free.area - blocked) / target - 1.0)
        if best is None or error < best[0]:
            best = (error, builder)
        if error < _AREA_TOLERANCE:
            break
        share = blocked / builder.free.area
    metadata = {"generator": config.kind, "target_area_m2": target, "layout": layout.layout}
    return best[1].finish(config.scene_name, config.kind, style, metadata)


def fit_length(area_of: Callable[[float], float], target: float, bounds: tuple[float, float, float]) -> float:
    """The length whose structure has about ``target`` free area: secant steps kept inside a bracket.

    ``bounds`` is (shortest, first guess, longest). The area grows with the length, in steps where rooms or
    cross corridors appear, so the best length tried is returned.
    """
    lo, length, hi = bounds
    below: tuple[float, float] | None = None  # (length, area) with area < target
    above: tuple[float, float] | None = None
    best = (float("inf"), length)
    for _ in range(14):
        area = area_of(length)
        error = abs(area / target - 1.0)
        best = min(best, (error, length))
        if error < _LENGTH_TOLERANCE:
            break
        if area < target:
            below = (length, area) if below is None or length > below[0] else below
        else:
            above = (length, area) if above is None or length < above[0] else above
        if below and above:
            (l0, a0), (l1, a1) = below, above
            step = l0 + (target - a0) * (l1 - l0) / max(a1 - a0, 1e-9)
            # Stay strictly inside the bracket, so that every step shrinks it.
            length = min(max(step, l0 + 0.1 * (l1 - l0)), l1 - 0.1 * (l1 - l0))
        else:
            length = min(max(length * target / max(area, 1e-9), lo), hi)
            if (below and length <= below[0]) or (above and length >= above[0]):
                break
    return best[1]
