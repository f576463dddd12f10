"""What the simulator and the hint finder ask of a renderer, which :mod:`signnav.sim.render_fast` and
:mod:`signnav.sim.render_mesh` both provide, and what the two share so that they give the same picture."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from signnav.scenes.mesh_signs import SIGN_ATLAS_PX_PER_M
from signnav.sim.camera import CameraConfig

# Sign textures sharper than the GLB's, so that the arrow stays legible in the hint's close-up crop.
RENDER_SIGN_PX_PER_M = 2 * SIGN_ATLAS_PX_PER_M


class Renderer(Protocol):
    """RGB-D images of a scene from any pose, through ``camera``.

    ``render`` returns RGB (H, W, 3) uint8 and depth (H, W) float32 (metres along the optical axis, clipped
    at ``camera.max_depth``) from ``pose`` (x, y, heading); a ``window`` (x0, y0, x1, y1) in the image's
    pixels renders only that part of the view, at ``size`` (width, height), as a crop of a sharper frame.
    """

    camera: CameraConfig

    def render(
        self,
        pose: np.ndarray,
        window: tuple[float, float, float, float] | None = None,
        size: tuple[int, int] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]: ...
