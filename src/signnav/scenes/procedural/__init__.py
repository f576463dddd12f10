"""Procedural buildings: hospitals, airport terminals and office floors as FloorPlans.

Example::

    import numpy as np
    from signnav.scenes.procedural import ProceduralConfig, generate_floor_plan

    plan = generate_floor_plan(ProceduralConfig("hospital", target_area_m2=1000), np.random.default_rng(0))
"""

from signnav.scenes.procedural.config import ProceduralConfig
from signnav.scenes.procedural.generator import generate_floor_plan

__all__ = ["ProceduralConfig", "generate_floor_plan"]
