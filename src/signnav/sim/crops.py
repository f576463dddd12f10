"""The hint crop: the picture of the glyph the agent reads, cut from a camera image and resampled to a square.

A real robot runs its sign detector on the full-resolution image of its colour camera and shrinks that image
for its policy; the crop it hands on is cut from the full-resolution image. Here that image is the *sensor*:
the agent's camera at ``sensor_width_px`` pixels across, the same field of view. :func:`sensor_crop` renders
the crop's window at the sensor's own pixel count and resamples it to the crop's size, so a crop never holds
more detail than that sensor would have seen: a glyph that covers fewer sensor pixels than the crop is
upsampled (blurred), not rendered sharper. :func:`observation_crop` cuts the crop from the agent's own RGB
image instead, as a robot with one low-resolution camera would have to.

Resampling is Pillow's bilinear filter (antialiased when it shrinks), as ``cv2.resize`` or torchvision would
do on a robot.
"""

from __future__ import annotations

import numpy as np
from PIL import Image

from signnav.sim.camera import CameraConfig
from signnav.sim.renderer import Renderer

Window = tuple[float, float, float, float]


def crop_window(box: np.ndarray, margin: float, camera: CameraConfig) -> Window:
    """The part of the image a crop shows: ``box`` (x0, y0, x1, y1, image pixels) grown by ``margin`` times
    its size on each side, cut at the image's border (the sensor sees no more of the world than the image)."""
    w, h = box[2] - box[0], box[3] - box[1]
    return (
        max(0.0, float(box[0] - margin * w)),
        max(0.0, float(box[1] - margin * h)),
        min(float(camera.width), float(box[2] + margin * w)),
        min(float(camera.height), float(box[3] + margin * h)),
    )


def sensor_pixels(window: Window, camera: CameraConfig, sensor_width_px: int) -> tuple[float, float]:
    """(width, height) of ``window`` (image pixels) in the pixels of a sensor ``sensor_width_px`` wide with
    the camera's field of view."""
    scale = sensor_width_px / camera.width
    return (window[2] - window[0]) * scale, (window[3] - window[1]) * scale


def sensor_crop(
    renderer: Renderer, pose: np.ndarray, window: Window, size: int, sensor_width_px: int
) -> np.ndarray:
    """(size, size, 3) uint8: ``window`` of the view from ``pose`` as a sensor ``sensor_width_px`` wide sees
    it, resampled to ``size``.

    The window is rendered at its pixel count on the sensor, or at ``size`` where the sensor has more pixels
    than that (the renderer filters textures by a pixel's footprint, so rendering straight at ``size`` is what
    shrinking the sensor's pixels would give, at a fraction of the cost)."""
    width, height = sensor_pixels(window, renderer.camera, sensor_width_px)
    pixels = (min(size, max(1, round(width))), min(size, max(1, round(height))))
    patch, _ = renderer.render(pose, window=window, size=pixels)
    if pixels == (size, size):
        return patch
    return resize(patch, size)


def observation_crop(rgb: np.ndarray, window: Window, size: int) -> np.ndarray:
    """(size, size, 3) uint8: ``window`` (image pixels, inside the image) of the agent's RGB image, resampled
    to ``size``."""
    return resize(rgb, size, window)


def resize(image: np.ndarray, size: int, box: Window | None = None) -> np.ndarray:
    """(size, size, 3) uint8: ``image`` (H, W, 3) uint8, or its part ``box`` (x0, y0, x1, y1 in pixels, edges
    of pixels at integers), resampled bilinearly."""
    picture = Image.fromarray(np.ascontiguousarray(image))
    return np.asarray(picture.resize((size, size), Image.Resampling.BILINEAR, box=box), dtype=np.uint8)
