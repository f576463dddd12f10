"""The robot in the building: the camera, two renderers that give the same picture (a fast 2.5-D column
renderer and a general Embree one), the agent's motion and collision, the hint it reads, and the oracle.

- :mod:`signnav.sim.camera`: the pinhole camera and its conventions.
- :mod:`signnav.sim.renderer`: what a renderer provides; :mod:`signnav.sim.render_fast` (its segments and
  grid walk in :mod:`signnav.sim.render_fast_segments`, its kernels in
  :mod:`signnav.sim.render_fast_columns`), :mod:`signnav.sim.render_mesh`, :mod:`signnav.sim.shading`:
  rendering.
- :mod:`signnav.sim.agent`: actions, sliding along walls.
- :mod:`signnav.sim.hints`: which sign the agent reads, its box, feature and crop; :mod:`signnav.sim.glyphs`:
  the compiled visibility test; :mod:`signnav.sim.crops`: the crop cut from the sensor or the agent's image.
- :mod:`signnav.sim.noise`: the named noise profiles (clean, realistic, harsh).
- :mod:`signnav.sim.oracle`: the expert action from any pose.
- :mod:`signnav.sim.simulator`: one agent through one episode;
  :mod:`signnav.sim.bench`: ``signnav bench sim``.
"""
