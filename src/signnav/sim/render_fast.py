"""The fast renderer for 2.5-D scenes: one 2-D ray per image column, floor and ceiling in closed form.

Every procedural and imported scene is 2.5-D: vertical quads (walls, door jambs, obstacle sides, door leaves,
sign faces and backs) standing on a flat floor under a flat ceiling, with obstacles capped at their heights.
Seen from above each quad is a segment with a height range. For each image column the renderer walks a
uniform grid of segments along the column's ray (in the floor plane) and collects the quads it crosses,
nearest first, until a wall that spans floor to ceiling. A pixel of that column takes the first quad whose
height range holds the pixel's ray at the quad's depth; an obstacle's far side, crossed below its height,
means the ray came down on its cap; the pixels left see the floor or the ceiling, at depths solved in closed
form. Texturing and light are :mod:`signnav.sim.shading`'s, from the same parts as the mesh
(:func:`signnav.scenes.mesh.scene_parts`), so this renderer and :mod:`signnav.sim.render_mesh` give the
same picture.

:meth:`FastRenderer.render_batch` renders many poses in one call over all of numba's threads. The segments and
their grid are :mod:`signnav.sim.render_fast_segments`'s, the compiled column kernels
:mod:`signnav.sim.render_fast_columns`'s.
"""

from __future__ import annotations

import math

import numpy as np

from signnav.scenes.floorplan import Style
from signnav.scenes.mesh import MeshPart, scene_parts
from signnav.scenes.semantics import Scene
from signnav.scenes.textures import material_tile_m
from signnav.sim.camera import CameraConfig
from signnav.sim.render_fast_columns import ColumnScene, render_batch, render_one
from signnav.sim.render_fast_segments import build_segments
from signnav.sim.renderer import RENDER_SIGN_PX_PER_M
from signnav.sim.shading import SIGN_MIN_BRIGHTNESS, TextureBank

CELL_SIZE_M = 1.0


class FastRenderer:
    """RGB-D images of a 2.5-D scene from any pose, one 2-D ray per column.

    Args:
        scene: the scene (its floor plan and signs).
        camera: image size, field of view, camera height, depth clip.
        labels: draw place names on the signs, as the dataset's scenes were made.
        sign_px_per_m: resolution of the sign textures (sharper than the GLB's, for the hint crop).
    """

    def __init__(
        self,
        scene: Scene,
        camera: CameraConfig | None = None,
        labels: bool = False,
        sign_px_per_m: float = RENDER_SIGN_PX_PER_M,
    ) -> None:
        self.camera = camera or CameraConfig()
        self.scene = scene
        plan = scene.plan
        self.wall_height = float(plan.wall_height)
        parts = scene_parts(scene, labels=labels, sign_px_per_m=sign_px_per_m)
        self.bank = TextureBank(
            [p.image for p in parts], [SIGN_MIN_BRIGHTNESS if p.name == "signs" else 0.0 for p in parts]
        )
        tex_of = {p.name: i for i, p in enumerate(parts)}
        self.segments = build_segments(parts, self.bank, self.wall_height, CELL_SIZE_M)
        self.flats = _flat_table(parts, tex_of, self.bank, plan.style)
        self._scene = ColumnScene.of(
            self.segments,
            self.bank.arrays(),
            self.flats,
            float(self.camera.height_m),
            self.wall_height,
            float(self.camera.max_depth),
        )
        self._default_slopes: tuple[np.ndarray, np.ndarray, float] | None = None

    @property
    def segment_count(self) -> int:
        return len(self.segments.floats)

    def render(
        self,
        pose: np.ndarray,
        window: tuple[float, float, float, float] | None = None,
        size: tuple[int, int] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and depth (H, W) float32 (metres along the optical axis, clipped) from
        ``pose``.

        Args:
            pose: (x, y, heading) of the agent; the camera stands ``camera.height_m`` above (x, y).
            window: (x0, y0, x1, y1) in the image's pixels: render only that part of the view...
            size: ...at this (width, height), as a crop of a sharper frame.
        """
        cols, rows, focal = self._slopes(window, size)
        rgb = np.empty((len(rows), len(cols), 3), dtype=np.uint8)
        depth = np.empty((len(rows), len(cols)), dtype=np.float32)
        pose = np.asarray(pose, dtype=np.float64)
        render_one(self._scene, pose[0], pose[1], pose[2], cols, rows, focal, rgb, depth)
        return rgb, depth

    def render_batch(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """RGB (B, H, W, 3) and depth (B, H, W) for poses (B, 3), over all of numba's threads."""
        poses = np.ascontiguousarray(np.asarray(poses, dtype=np.float64).reshape(-1, 3))
        cols, rows, focal = self._slopes(None, None)
        rgb = np.empty((len(poses), len(rows), len(cols), 3), dtype=np.uint8)
        depth = np.empty((len(poses), len(rows), len(cols)), dtype=np.float32)
        render_batch(self._scene, poses, cols, rows, focal, rgb, depth)
        return rgb, depth

    def _slopes(self, window, size) -> tuple[np.ndarray, np.ndarray, float]:
        if window is not None:
            return self.camera.window_slopes(window, size)
        if self._default_slopes is None:
            self._default_slopes = self.camera.window_slopes()
        return self._default_slopes


def _flat_table(parts: list[MeshPart], tex_of: dict[str, int], bank: TextureBank, style: Style) -> np.ndarray:
    """Rows (texture, 1 / tile width, 1 / tile height, texels per metre) for floor, ceiling, obstacle caps."""
    table = np.full((3, 4), -1.0)
    for row, (part, material) in enumerate(
        (("floor", "floor"), ("ceiling", "ceiling"), ("obstacles", "obstacle"))
    ):
        if part not in tex_of:
            continue
        tex = tex_of[part]
        tile_w, tile_h = material_tile_m(material, style)
        table[row] = (
            tex,
            1.0 / tile_w,
            1.0 / tile_h,
            math.sqrt(bank.widths[tex] / tile_w * bank.heights[tex] / tile_h),
        )
    return table
