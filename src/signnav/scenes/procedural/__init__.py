"""Procedural buildings: hospitals, airport terminals and office floors as FloorPlans.

>>> plan = generate_floor_plan(ProceduralConfig("hospital", target_area_m2=1000), numpy.random.default_rng(0))
"""

from signnav.scenes.procedural.config import ProceduralConfig
from signnav.scenes.procedural.generator import generate_floor_plan

__all__ = ["ProceduralConfig", "generate_floor_plan"]
