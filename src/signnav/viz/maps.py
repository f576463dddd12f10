"""The one top-down raster drawer of runs: a scene's map (north up) with routes drawn over it, for videos
and for evaluation pictures. It draws what it is given and runs nothing.

(:mod:`signnav.viz.topdown` draws a scene's detailed figure, graph and signs included, for datasets.)
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from signnav.navigation.grid import NavGrid
from signnav.scenes.semantics import Scene

MAP_METRES_PER_PX = 0.1
_WALL = (58, 58, 58)
_FLOOR = (236, 236, 230)
_NAVIGABLE = (200, 224, 200)
_OBSTACLE = (140, 126, 110)
_REFERENCE = (40, 110, 220)
_PATH = (220, 40, 40)
_GOAL = (20, 150, 60)
_SIGN = (0, 92, 62)


@dataclass
class TopDown:
    """A raster map of a scene (north up) and the world-to-pixel transform."""

    image: np.ndarray
    origin: tuple[float, float]
    metres_per_px: float

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) to (column, row) pixel coordinates of ``image``."""
        xy = np.asarray(xy, dtype=np.float64)
        col = (xy[..., 0] - self.origin[0]) / self.metres_per_px
        row = self.image.shape[0] - (xy[..., 1] - self.origin[1]) / self.metres_per_px
        return np.stack([col, row], axis=-1)


def topdown_map(scene: Scene, grid: NavGrid, metres_per_px: float = MAP_METRES_PER_PX) -> TopDown:
    """The scene from above: walls dark, floor light, where the agent can stand green, furniture brown,
    signs."""
    step = max(1, int(round(metres_per_px / grid.resolution)))
    floor = grid.floor[::step, ::step]
    image = np.empty((*floor.shape, 3), dtype=np.uint8)
    image[:] = _WALL
    image[floor] = _FLOOR
    image[grid.navigable[::step, ::step]] = _NAVIGABLE
    image[floor & ~grid.free[::step, ::step]] = _OBSTACLE
    image = np.ascontiguousarray(image[::-1])  # row 0 is north
    top = TopDown(image, (float(grid.origin[0]), float(grid.origin[1])), grid.resolution * step)
    picture = Image.fromarray(top.image)
    draw = ImageDraw.Draw(picture)
    for face in scene.sign_faces:
        c, r = top.to_px(np.array(face.center[:2]))
        draw.rectangle([c - 1, r - 1, c + 1, r + 1], fill=_SIGN)
    top.image = np.asarray(picture)
    return top


def draw_route(
    top: TopDown,
    reference: np.ndarray,
    path: np.ndarray,
    goal: np.ndarray,
    goal_radius_m: float | None = None,
    start: np.ndarray | None = None,
    pose: np.ndarray | None = None,
    width: int = 2,
) -> tuple[Image.Image, np.ndarray]:
    """The map with the reference path (blue), the agent's path (red), the goal (green circle, of
    ``goal_radius_m`` or a small mark), the start (a blue dot) and the agent's pose (x, y, heading) as an
    arrow. Returns the picture and the drawn points in pixels (to crop around)."""
    picture = Image.fromarray(top.image)
    draw = ImageDraw.Draw(picture)
    ref = top.to_px(np.asarray(reference)[:, :2])
    draw.line([tuple(p) for p in ref], fill=_REFERENCE, width=width + 1)
    g = top.to_px(np.asarray(goal)[:2])
    r = 4.0 if goal_radius_m is None else goal_radius_m / top.metres_per_px
    draw.ellipse([g[0] - r, g[1] - r, g[0] + r, g[1] + r], outline=_GOAL, width=2)
    drawn = top.to_px(np.asarray(path)[:, :2]) if len(path) else np.empty((0, 2))
    if len(drawn) > 1:
        draw.line([tuple(p) for p in drawn], fill=_PATH, width=width)
    if start is not None:
        s = top.to_px(np.asarray(start)[:2])
        draw.ellipse([s[0] - 4, s[1] - 4, s[0] + 4, s[1] + 4], fill=_REFERENCE)
    if pose is not None:
        a = top.to_px(np.asarray(pose)[:2])
        tip = a + 6.0 * np.array([np.cos(pose[2]), -np.sin(pose[2])])
        draw.ellipse([a[0] - 3, a[1] - 3, a[0] + 3, a[1] + 3], fill=_PATH)
        draw.line([tuple(a), tuple(tip)], fill=(0, 0, 0), width=2)
    return picture, np.vstack([ref, drawn, g[None]])


def route_panel(
    top: TopDown, reference: np.ndarray, path: np.ndarray, goal: np.ndarray, height: int, pose: np.ndarray
) -> Image.Image:
    """The route cropped to a square around the episode, scaled to ``height`` (a video's map panel)."""
    picture, points = draw_route(top, reference, path, goal, pose=pose)
    lo, hi = points.min(axis=0) - 30, points.max(axis=0) + 30
    side, centre = max(hi - lo), (lo + hi) / 2
    box = tuple(
        int(v)
        for v in (centre[0] - side / 2, centre[1] - side / 2, centre[0] + side / 2, centre[1] + side / 2)
    )
    return picture.crop(box).resize((height, height), Image.BILINEAR)


def route_picture(
    top: TopDown,
    reference: np.ndarray,
    path: np.ndarray,
    goal: np.ndarray,
    goal_radius_m: float,
    start: np.ndarray,
    caption: str,
) -> bytes:
    """An episode's route, cropped around it, with a caption line above: a PNG's bytes."""
    picture, points = draw_route(top, reference, path, goal, goal_radius_m, start, width=2)
    lo, hi = points.min(axis=0) - 40, points.max(axis=0) + 40
    crop = picture.crop((int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1])))
    framed = Image.new("RGB", (crop.width, crop.height + 16), (255, 255, 255))
    framed.paste(crop, (0, 16))
    ImageDraw.Draw(framed).text((3, 2), caption, fill=(0, 0, 0))
    buffer = io.BytesIO()
    framed.save(buffer, format="PNG")
    return buffer.getvalue()
