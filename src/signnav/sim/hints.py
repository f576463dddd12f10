"""The hint: the arrow the agent reads, on a sign it can see, for the episode's destination.

Among the rows that serve the destination (on the decision points' faces, and the arrival mark at its goal), a
row's glyph is *visible* when its face is in front of the camera and turned to it within ``max_view_angle_deg``,
its centre is within ``reading_distance`` and inside the image, it is at least ``min_pixels`` tall in the image,
and the depth image shows nothing in front of it (most of five points across the glyph must be seen). The
hint is the visible glyph that looks largest. Its box is the glyph's bounding box in the RGB image's pixels
(clipped to the image); its crop is the box rendered again at ``crop_size`` pixels, as if cut from a sharper
frame, so the arrow is legible in it however small it is in the image; its feature is the paper's
``[x_min / W, y_min / H, x_max / W, y_max / H, w * h / (W * H)]``. With no hint, the box and feature are
zeros and the crop is black.

Optional noise (off by default) stands for a real detector: missed detections, box jitter and reading the
wrong row of the face. It is drawn from the generator passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from signnav.scenes.mesh_signs import sign_face_corners
from signnav.scenes.semantics import Scene
from signnav.scenes.textures import glyph_box_in_face
from signnav.sim.camera import CameraConfig
from signnav.sim.renderer import Renderer


@dataclass(frozen=True)
class HintConfig:
    """When a sign's arrow counts as seen, and how the hint is given.

    Attributes:
        crop_size: the crop's width and height, pixels.
        reading_distance: farthest a glyph can be read from, metres.
        max_view_angle_deg: largest angle between a face's normal and the direction to the camera.
        min_pixels: least height of the glyph in the RGB image, pixels.
        crop_margin: the crop shows this fraction of the box's size beyond each side of it.
        miss_rate: probability that a visible hint is missed (noise; 0: none).
        box_jitter: standard deviation of each box edge, as a fraction of the box's size (noise).
        wrong_row_rate: probability of reading another row of the same face (noise).
    """

    crop_size: int = 64
    reading_distance: float = 10.0
    max_view_angle_deg: float = 70.0
    min_pixels: float = 3.0
    crop_margin: float = 0.1
    miss_rate: float = 0.0
    box_jitter: float = 0.0
    wrong_row_rate: float = 0.0

    def __post_init__(self) -> None:
        if not 8 <= self.crop_size <= 512:
            raise ValueError(f"HintConfig.crop_size must be in [8, 512], got {self.crop_size}")
        if self.reading_distance <= 0:
            raise ValueError(f"HintConfig.reading_distance must be > 0, got {self.reading_distance}")
        if not 0.0 < self.max_view_angle_deg <= 90.0:
            raise ValueError(
                f"HintConfig.max_view_angle_deg must be in (0, 90], got {self.max_view_angle_deg}"
            )
        if self.min_pixels < 0 or self.crop_margin < 0 or self.box_jitter < 0:
            raise ValueError("HintConfig.min_pixels, crop_margin and box_jitter must be >= 0")
        for name in ("miss_rate", "wrong_row_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"HintConfig.{name} must be in [0, 1], got {getattr(self, name)}")

    @property
    def noisy(self) -> bool:
        return bool(self.miss_rate or self.box_jitter or self.wrong_row_rate)


@dataclass(frozen=True)
class Hint:
    """What the agent is given of the sign it reads.

    Attributes:
        visible: whether a hint is shown.
        box: [x_min, y_min, x_max, y_max] in the RGB image's pixels (zeros without a hint).
        feature: the paper's 5-number box feature, float32 (zeros without a hint).
        crop: (crop_size, crop_size, 3) uint8 (black without a hint).
        face: index of the sign face read, or None (for debugging and pictures; not for agents).
        row: index of the row read on that face, or None.
    """

    visible: bool
    box: np.ndarray
    feature: np.ndarray
    crop: np.ndarray
    face: int | None = None
    row: int | None = None


_SAMPLES = np.array([(0.5, 0.5), (0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)])


class PlaceGlyphs(NamedTuple):
    """The glyphs of the rows that serve one place, as the compiled visibility test takes them.

    Attributes:
        rows: (K, 2) int64 (face, row) of each.
        corners: (K, 4, 3) world corners (:meth:`HintFinder.glyph_corners`).
        centres: (K, 3) their means.
        normals: (K, 2) unit normal of the face, in the floor plane.
        samples: (K, 5, 3) the points checked for occlusion, the centre first.
    """

    rows: np.ndarray
    corners: np.ndarray
    centres: np.ndarray
    normals: np.ndarray
    samples: np.ndarray


class Sight(NamedTuple):
    """The camera and the rules of :class:`HintConfig` that say whether a glyph is seen (see the module)."""

    camera_height: float
    width: int
    height: int
    focal: float
    max_depth: float
    reading_distance: float
    cos_max_angle: float
    min_pixels: float


class HintFinder:
    """Finds the hint for a destination in a scene, from a pose and the depth image rendered there."""

    def __init__(
        self, scene: Scene, camera: CameraConfig, config: HintConfig | None = None, labels: bool = False
    ) -> None:
        self.scene = scene
        self.camera = camera
        self.config = config or HintConfig()
        self.labels = labels
        faces = scene.sign_faces
        self._corners = sign_face_corners(faces) if faces else np.zeros((0, 4, 3))
        self._normals = np.array(
            [[math.cos(f.normal_heading), math.sin(f.normal_heading)] for f in faces]
        ).reshape(-1, 2)
        self._glyphs: dict[tuple[int, int], np.ndarray] = {}
        self._rows_for: dict[str, list[tuple[int, int]]] = {}
        self._place_glyphs: dict[str, PlaceGlyphs] = {}
        self._sight = Sight(
            camera.height_m,
            camera.width,
            camera.height,
            camera.focal_px,
            camera.max_depth,
            self.config.reading_distance,
            math.cos(math.radians(self.config.max_view_angle_deg)),
            self.config.min_pixels,
        )

    def candidates(self, place: str) -> list[tuple[int, int]]:
        """(face, row) of every row in the scene that serves ``place``."""
        if place not in self._rows_for:
            self._rows_for[place] = [
                (f.index, r)
                for f in self.scene.sign_faces
                for r, row in enumerate(f.rows)
                if place in row.places
            ]
        return self._rows_for[place]

    def glyph_corners(self, face: int, row: int) -> np.ndarray:
        """World corners (4, 3) of a row's glyph: top-left, top-right, bottom-right, bottom-left as read."""
        key = (face, row)
        if key not in self._glyphs:
            u0, v0, u1, v1 = glyph_box_in_face(self.scene.sign_faces[face], row, self.labels)
            lb, rb, rt, lt = self._corners[face]

            def at(u: float, v: float) -> np.ndarray:  # u left to right, v top to bottom
                top = lt + u * (rt - lt)
                bottom = lb + u * (rb - lb)
                return top + v * (bottom - top)

            self._glyphs[key] = np.array([at(u0, v0), at(u1, v0), at(u1, v1), at(u0, v1)])
        return self._glyphs[key]

    def _glyphs_serving(self, place: str) -> PlaceGlyphs:
        """The glyphs of the rows serving ``place``, computed once per place."""
        if place not in self._place_glyphs:
            found = self.candidates(place)
            corners = np.array([self.glyph_corners(f, r) for f, r in found]).reshape(-1, 4, 3)
            top_left, across, down = (
                corners[:, 0],
                corners[:, 1] - corners[:, 0],
                corners[:, 3] - corners[:, 0],
            )
            samples = (
                top_left[:, None]
                + _SAMPLES[None, :, :1] * across[:, None]
                + _SAMPLES[None, :, 1:] * down[:, None]
            )
            normals = self._normals[[f for f, _ in found]].reshape(-1, 2)
            self._place_glyphs[place] = PlaceGlyphs(
                np.array(found, dtype=np.int64).reshape(-1, 2),
                corners,
                corners.mean(axis=1),
                normals,
                samples,
            )
        return self._place_glyphs[place]

    def find(
        self,
        pose: np.ndarray,
        place: str,
        depth: np.ndarray,
        renderer: Renderer,
        rng: np.random.Generator | None = None,
    ) -> Hint:
        """The hint for ``place`` seen from ``pose`` (x, y, heading), given the depth image rendered there."""
        config = self.config
        pose = np.asarray(pose, dtype=np.float64)
        found = self._visible(pose, place, depth)
        if found is None:
            return self.empty()
        face, row, box = found
        if config.noisy and rng is not None:
            if config.miss_rate and rng.random() < config.miss_rate:
                return self.empty()
            rows = len(self.scene.sign_faces[face].rows)
            if config.wrong_row_rate and rows > 1 and rng.random() < config.wrong_row_rate:
                row = int((row + rng.integers(1, rows)) % rows)
                other = self._box(pose, self.glyph_corners(face, row))
                box = other if other is not None else box
            if config.box_jitter:
                size = np.array([box[2] - box[0], box[3] - box[1]] * 2)
                box = box + rng.normal(0.0, config.box_jitter, 4) * size
                box = self._clip(
                    np.array(
                        [min(box[0], box[2]), min(box[1], box[3]), max(box[0], box[2]), max(box[1], box[3])]
                    )
                )
                if box is None:
                    return self.empty()
        return self._hint(pose, renderer, face, row, np.asarray(box, dtype=np.float64))

    def empty(self) -> Hint:
        size = self.config.crop_size
        return Hint(
            False, np.zeros(4), np.zeros(5, dtype=np.float32), np.zeros((size, size, 3), dtype=np.uint8)
        )

    def _hint(self, pose: np.ndarray, renderer: Renderer, face: int, row: int, box: np.ndarray) -> Hint:
        cam = self.camera
        w, h = box[2] - box[0], box[3] - box[1]
        m = self.config.crop_margin
        window = (box[0] - m * w, box[1] - m * h, box[2] + m * w, box[3] + m * h)
        size = self.config.crop_size
        crop, _ = renderer.render(pose, window=window, size=(size, size))
        feature = np.array(
            [
                box[0] / cam.width,
                box[1] / cam.height,
                box[2] / cam.width,
                box[3] / cam.height,
                w * h / (cam.width * cam.height),
            ],
            dtype=np.float32,
        )
        return Hint(True, box, feature, crop, face, row)

    def _visible(self, pose: np.ndarray, place: str, depth: np.ndarray) -> tuple[int, int, np.ndarray] | None:
        """(face, row, box) of the visible glyph for ``place`` that looks tallest, or None."""
        glyphs = self._glyphs_serving(place)
        if len(glyphs.rows) == 0:
            return None
        box = np.zeros(4)
        best = _best_visible(
            glyphs,
            self._sight,
            float(pose[0]),
            float(pose[1]),
            float(pose[2]),
            np.ascontiguousarray(depth),
            box,
        )
        if best < 0:
            return None
        clipped = self._clip(box)
        if clipped is None:
            return None
        face, row = (int(x) for x in glyphs.rows[best])
        return face, row, clipped

    def _box(self, pose: np.ndarray, corners: np.ndarray) -> np.ndarray | None:
        u, v, d = self.camera.project(pose, corners)
        if (d <= 0.05).any():
            return None
        return self._clip(np.array([u.min(), v.min(), u.max(), v.max()]))

    def _clip(self, box: np.ndarray) -> np.ndarray | None:
        cam = self.camera
        clipped = np.array(
            [
                max(box[0], 0.0),
                max(box[1], 0.0),
                min(box[2], float(cam.width)),
                min(box[3], float(cam.height)),
            ]
        )
        if clipped[2] - clipped[0] < 0.5 or clipped[3] - clipped[1] < 0.5:
            return None
        return clipped


@numba.njit(cache=True, inline="always")
def _project(sight, px, py, fx, fy, rx, ry, x, y, z):
    """(u, v, depth) of a world point in the image of a camera at (px, py) looking along (fx, fy)."""
    dx = x - px
    dy = y - py
    d = dx * fx + dy * fy
    safe = d if abs(d) > 1e-9 else 1e-9
    u = sight.width / 2.0 + sight.focal * (dx * rx + dy * ry) / safe
    v = sight.height / 2.0 - sight.focal * (z - sight.camera_height) / safe
    return u, v, d


@numba.njit(cache=True)
def _best_visible(glyphs, sight, px, py, heading, depth, box) -> int:
    """Index of the visible glyph that looks tallest (its box into ``box``), or -1. See the module's rules."""
    fx = math.cos(heading)
    fy = math.sin(heading)
    rx = math.sin(heading)
    ry = -math.cos(heading)
    width = sight.width
    height = sight.height
    best = -1
    best_tall = -1.0
    for k in range(glyphs.corners.shape[0]):
        centre = glyphs.centres[k]
        ex = px - centre[0]
        ey = py - centre[1]
        ez = sight.camera_height - centre[2]
        flat = math.sqrt(ex * ex + ey * ey)
        if flat < 1e-6 or math.sqrt(flat * flat + ez * ez) > sight.reading_distance:
            continue
        if ex * glyphs.normals[k, 0] + ey * glyphs.normals[k, 1] < sight.cos_max_angle * flat:
            continue
        cu, cv, cd = _project(sight, px, py, fx, fy, rx, ry, centre[0], centre[1], centre[2])
        if cd <= 0.05 or cu < 0 or cu >= width or cv < 0 or cv >= height:
            continue
        umin = 1e30
        umax = -1e30
        vmin = 1e30
        vmax = -1e30
        behind = False
        for j in range(4):
            corner = glyphs.corners[k, j]
            u, v, d = _project(sight, px, py, fx, fy, rx, ry, corner[0], corner[1], corner[2])
            if d <= 0.05:
                behind = True
            umin = min(umin, u)
            umax = max(umax, u)
            vmin = min(vmin, v)
            vmax = max(vmax, v)
        tall = vmax - vmin
        if behind or tall < sight.min_pixels or tall <= best_tall:
            continue
        if not _seen(glyphs.samples[k], sight, px, py, fx, fy, rx, ry, depth):
            continue
        best = k
        best_tall = tall
        box[0] = umin
        box[1] = vmin
        box[2] = umax
        box[3] = vmax
    return best


@numba.njit(cache=True, inline="always")
def _seen(samples, sight, px, py, fx, fy, rx, ry, depth) -> bool:
    """Whether depth shows the glyph of occlusion ``samples`` (5, 3): most of the samples in the image, its
    centre (the first) among them, are what depth sees."""
    width = sight.width
    height = sight.height
    inside = 0
    seen = 0
    centre_seen = False
    for j in range(samples.shape[0]):
        u, v, d = _project(sight, px, py, fx, fy, rx, ry, samples[j, 0], samples[j, 1], samples[j, 2])
        if d <= 0.05 or u < 0 or u >= width or v < 0 or v >= height:
            continue
        inside += 1
        expected = min(d, sight.max_depth)
        if depth[int(v), int(u)] >= expected - max(0.05, 0.02 * expected):
            seen += 1
            if j == 0:
                centre_seen = True
    return centre_seen and 2 * seen > inside
