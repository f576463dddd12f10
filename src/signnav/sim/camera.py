"""The agent's camera: a pinhole with square pixels, level with the floor, at a height above it.

A pixel's ray in the camera frame is ``forward + x * right + y * up`` with ``x`` and ``y`` its *slopes*
(``x = (column centre - W / 2) / f``, ``y = (H / 2 - row centre) / f``, ``f`` the focal length in pixels).
With that unnormalised direction the ray parameter is the depth along the optical axis, which is what a depth
image holds; both renderers use it. A *window* ``(x0, y0, x1, y1)`` in the image's pixel coordinates may be
rendered at any resolution, as a crop of a sharper frame (the hint crop is one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MIN_SIZE_PX = 8
MAX_SIZE_PX = 2048


@dataclass(frozen=True)
class CameraConfig:
    """What the agent's camera is.

    Attributes:
        width: image width, pixels (64 to 512 in the paper's range; 8 to 2048 accepted).
        height: image height, pixels.
        hfov_deg: horizontal field of view, degrees.
        height_m: the camera's height above the floor, metres (VLN-CE: 1.25).
        max_depth: depth images are clipped here, metres.
    """

    width: int = 128
    height: int = 128
    hfov_deg: float = 90.0
    height_m: float = 1.25
    max_depth: float = 10.0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or not MIN_SIZE_PX <= value <= MAX_SIZE_PX:
                raise ValueError(
                    f"CameraConfig.{name} must be an integer in [{MIN_SIZE_PX}, {MAX_SIZE_PX}], got {value!r}"
                )
        if not 10.0 <= self.hfov_deg <= 170.0:
            raise ValueError(f"CameraConfig.hfov_deg must be in [10, 170], got {self.hfov_deg}")
        if not 0.05 <= self.height_m <= 10.0:
            raise ValueError(f"CameraConfig.height_m must be in [0.05, 10] m, got {self.height_m}")
        if not 0.1 <= self.max_depth <= 1000.0:
            raise ValueError(f"CameraConfig.max_depth must be in [0.1, 1000] m, got {self.max_depth}")

    @property
    def focal_px(self) -> float:
        """Focal length in pixels."""
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    def column_slopes(self, x0: float = 0.0, x1: float | None = None, count: int | None = None) -> np.ndarray:
        """Slopes ``x`` of ``count`` evenly spaced columns covering pixels [x0, x1) of the image."""
        x1 = self.width if x1 is None else x1
        count = self.width if count is None else count
        centres = x0 + (np.arange(count) + 0.5) * ((x1 - x0) / count)
        return (centres - self.width / 2.0) / self.focal_px

    def row_slopes(self, y0: float = 0.0, y1: float | None = None, count: int | None = None) -> np.ndarray:
        """Slopes ``y`` of ``count`` evenly spaced rows covering pixels [y0, y1) of the image, top row
        first."""
        y1 = self.height if y1 is None else y1
        count = self.height if count is None else count
        centres = y0 + (np.arange(count) + 0.5) * ((y1 - y0) / count)
        return (self.height / 2.0 - centres) / self.focal_px

    def window_slopes(
        self, window: tuple[float, float, float, float] | None = None, size: tuple[int, int] | None = None
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """(column slopes, row slopes, focal length in pixels) of the whole image, or of ``window`` (x0, y0,
        x1, y1 in the image's pixels) rendered at ``size`` (width, height): a crop as sharp as its own pixels,
        its focal length the image's times the magnification."""
        if window is None:
            return self.column_slopes(), self.row_slopes(), self.focal_px
        x0, y0, x1, y1 = (float(v) for v in window)
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"render window must have x1 > x0 and y1 > y0, got {window}")
        width, height = size if size is not None else (self.width, self.height)
        focal = self.focal_px * max(width / (x1 - x0), height / (y1 - y0))
        return self.column_slopes(x0, x1, width), self.row_slopes(y0, y1, height), focal

    def project(self, pose: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Image coordinates of world points (..., 3) seen from ``pose`` (x, y, heading).

        Returns:
            (u, v, depth): u to the right and v down in pixels (pixel centres at half-integers), and the
            depth along the optical axis in metres (<= 0 behind the camera, where u and v mean nothing).
        """
        x, y, heading = (float(v) for v in pose[:3])
        forward = np.array([math.cos(heading), math.sin(heading)])
        right = np.array([math.sin(heading), -math.cos(heading)])
        rel = np.asarray(points, dtype=np.float64)[..., :2] - [x, y]
        depth = rel @ forward
        safe = np.where(np.abs(depth) < 1e-9, 1e-9, depth)
        u = self.width / 2.0 + self.focal_px * (rel @ right) / safe
        v = self.height / 2.0 - self.focal_px * (np.asarray(points)[..., 2] - self.height_m) / safe
        return u, v, depth


def camera_basis(heading: float) -> tuple[np.ndarray, np.ndarray]:
    """(forward, right) unit vectors in the floor plane for a camera turned to ``heading``."""
    return (
        np.array([math.cos(heading), math.sin(heading)]),
        np.array([math.sin(heading), -math.cos(heading)]),
    )
