"""The hint: the arrow the agent reads, on a sign it can see, for the episode's destination.

Among the rows that serve the destination (on the decision points' faces, and the arrival mark at its goal), a
row's glyph is *visible* when its face is in front of the camera and turned to it within
``max_view_angle_deg``, its centre is within ``reading_distance`` and inside the image, it is at least
``min_sensor_pixels`` tall in the image of the sensor the crop is cut from (:class:`HintConfig`), and the
depth image shows nothing in front of it (most of five points across the glyph must be seen). The hint is the
visible glyph that looks largest. Its box is the glyph's bounding box in the agent's RGB image's pixels
(clipped to the image); its feature is the paper's
``[x_min / W, y_min / H, x_max / W, y_max / H, w * h / (W * H)]``; its crop is the box (with a margin) cut
from the sensor's image, or from the agent's own image, and resampled to ``crop_size``
(:mod:`signnav.sim.crops`). With no hint, the box and feature are zeros and the crop is black.

Optional noise (off by default; see :mod:`signnav.sim.noise` for named profiles) stands for a real detector:
missed detections, box jitter and reading the wrong row of the face. It is drawn from the generator passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from signnav.scenes.mesh_signs import sign_face_corners
from signnav.scenes.semantics import Scene
from signnav.scenes.textures import glyph_box_in_face
from signnav.sim.camera import CameraConfig
from signnav.sim.crops import crop_window, observation_crop, sensor_crop
from signnav.sim.glyphs import best_visible
from signnav.sim.renderer import Renderer

CropSource = Literal["sensor", "observation"]
CROP_SOURCES: tuple[str, ...] = get_args(CropSource)
ARRIVAL = "arrival"


@dataclass(frozen=True)
class HintConfig:
    """When a sign's arrow counts as seen, and how the hint is given.

    **The sensor.** A real robot runs its sign detector on the full image of a colour camera and gives its
    policy a smaller copy; the hint's crop is cut from the full image. That camera is the *sensor*: the
    agent's camera with ``sensor_width_px`` pixels across the same field of view (by default 1280, a common
    colour camera's width, e.g. an Intel RealSense D435's colour stream at 1280 x 720). The crop holds no more
    detail than the sensor saw (a glyph covering fewer sensor pixels than ``crop_size`` is upsampled, so
    blurred), and whether a glyph is read depends on its size on the sensor, not in the agent's image, so the
    agent's image size changes what the agent sees, not which signs it is told about. The box stays in the
    agent's image pixels (the paper's box feature is relative to that image).

    **Distance and angle.** Faces are vertical and the camera level, so a glyph of side ``g`` metres at depth
    ``d`` is ``g * f / d`` sensor pixels tall, ``f = sensor_width_px / (2 tan(hfov / 2))`` (640 for the
    defaults at 90 degrees). ``min_sensor_pixels`` thus sets a reading distance per glyph size: the default 30
    reads the LSI signs' 0.25 m glyphs to 5.3 m and their smallest (0.16 m) to 3.4 m; ``reading_distance``
    is an outer bound that binds only for larger glyphs or sharper sensors (0.25 m glyphs on a 3840 px sensor
    reach 15 m). Turning a face away by an angle shortens the glyph's width by its cosine, not its height, so
    the height rule does not depend on the facing angle; ``max_view_angle_deg`` is what stops a glyph being
    read edge on (at 70 degrees it is a third as wide as it is tall).

    **The arrival mark** (a ring on a sign at each place's goal, the hint when the agent is there) is
    signnav's addition: the paper's robot asks a vision-language model whether it has arrived.
    ``arrival_hint=False`` never gives it as the hint, so an agent must decide STOP from what it sees.

    Attributes:
        crop_size: the crop's width and height, pixels.
        sensor_width_px: width in pixels of the sensor the crop is cut from, at the agent camera's field of
            view.
        crop_from: "sensor" (cut from the sensor's image) or "observation" (the box region of the agent's own
            RGB image, resized to ``crop_size``).
        reading_distance: farthest a glyph can be read from, metres.
        max_view_angle_deg: largest angle between a face's normal and the direction to the camera.
        min_sensor_pixels: least height of the glyph in the sensor's image, pixels. The default 30 is the rule
            it replaced (3 pixels of the 128 px image) carried to the sensor, and near the 32 x 32 pixels
            under which COCO counts an object as small and detectors' recall falls. Following the oracle over
            100 lsi val_seen episodes (``benchmarks/hint_reading.py``), 28 gives a hint in 5 % more frames and
            32 in 6 % fewer (1 % fewer distinct glyphs); with 32 the rule agent's SR there was 0.67, not 0.70.
        crop_margin: the crop shows this fraction of the box's size beyond each side of it (within the image).
        arrival_hint: whether a place's arrival mark is given as the hint (signnav's addition, see above).
        miss_rate: probability that a visible hint is missed (noise; 0: none).
        box_jitter: standard deviation of each box edge, as a fraction of the box's size (noise).
        wrong_row_rate: probability of reading another row of the same face (noise).
    """

    crop_size: int = 64
    sensor_width_px: int = 1280
    crop_from: CropSource = "sensor"
    reading_distance: float = 10.0
    max_view_angle_deg: float = 70.0
    min_sensor_pixels: float = 30.0
    crop_margin: float = 0.1
    arrival_hint: bool = True
    miss_rate: float = 0.0
    box_jitter: float = 0.0
    wrong_row_rate: float = 0.0

    def __post_init__(self) -> None:
        if not 8 <= self.crop_size <= 512:
            raise ValueError(f"HintConfig.crop_size must be in [8, 512], got {self.crop_size}")
        width = self.sensor_width_px
        if isinstance(width, bool) or not isinstance(width, (int, np.integer)) or not 8 <= width <= 16384:
            raise ValueError(f"HintConfig.sensor_width_px must be an integer in [8, 16384], got {width!r}")
        if self.crop_from not in CROP_SOURCES:
            raise ValueError(f"HintConfig.crop_from must be one of {CROP_SOURCES}, got {self.crop_from!r}")
        if self.reading_distance <= 0:
            raise ValueError(f"HintConfig.reading_distance must be > 0, got {self.reading_distance}")
        if not 0.0 < self.max_view_angle_deg <= 90.0:
            raise ValueError(
                f"HintConfig.max_view_angle_deg must be in (0, 90], got {self.max_view_angle_deg}"
            )
        if self.min_sensor_pixels < 0 or self.crop_margin < 0 or self.box_jitter < 0:
            raise ValueError("HintConfig.min_sensor_pixels, crop_margin and box_jitter must be >= 0")
        if not isinstance(self.arrival_hint, (bool, np.bool_)):
            raise ValueError(f"HintConfig.arrival_hint must be True or False, got {self.arrival_hint!r}")
        for name in ("miss_rate", "wrong_row_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"HintConfig.{name} must be in [0, 1], got {getattr(self, name)}")

    @property
    def noisy(self) -> bool:
        return bool(self.miss_rate or self.box_jitter or self.wrong_row_rate)

    def min_image_pixels(self, camera: CameraConfig) -> float:
        """``min_sensor_pixels`` in the pixels of ``camera``'s image."""
        return self.min_sensor_pixels * camera.width / self.sensor_width_px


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
        self._place_arrays: dict[str, tuple[np.ndarray, ...]] = {}

    def candidates(self, place: str) -> list[tuple[int, int]]:
        """(face, row) of every row in the scene that serves ``place`` and may be the hint (an arrival mark
        only with ``arrival_hint``)."""
        if place not in self._rows_for:
            self._rows_for[place] = [
                (f.index, r)
                for f in self.scene.sign_faces
                for r, row in enumerate(f.rows)
                if place in row.places and self._may_read(row.arrow)
            ]
        return self._rows_for[place]

    def _may_read(self, arrow: str) -> bool:
        return self.config.arrival_hint or arrow != ARRIVAL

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

    def _arrays(self, place: str) -> tuple[np.ndarray, ...]:
        """(candidates (K, 2), glyph corners (K, 4, 3), centres (K, 3), normals (K, 2), occlusion samples
        (K, 5, 3)) of the rows serving ``place``, computed once per place."""
        if place not in self._place_arrays:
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
            self._place_arrays[place] = (
                np.array(found, dtype=np.int64).reshape(-1, 2),
                corners,
                corners.mean(axis=1),
                normals,
                samples,
            )
        return self._place_arrays[place]

    def find(
        self,
        pose: np.ndarray,
        place: str,
        depth: np.ndarray,
        renderer: Renderer,
        rng: np.random.Generator | None = None,
        rgb: np.ndarray | None = None,
    ) -> Hint:
        """The hint for ``place`` seen from ``pose`` (x, y, heading), given the depth image rendered there
        (and the RGB image, which ``crop_from="observation"`` cuts the crop from)."""
        config = self.config
        if config.crop_from == "observation" and rgb is None:
            raise ValueError('HintConfig.crop_from="observation" needs the RGB image: find(..., rgb=...)')
        pose = np.asarray(pose, dtype=np.float64)
        found = self._visible(pose, place, depth)
        if found is None:
            return self.empty()
        face, row, box = found
        if config.noisy and rng is not None:
            if config.miss_rate and rng.random() < config.miss_rate:
                return self.empty()
            rows = self.scene.sign_faces[face].rows
            others = [r for r, content in enumerate(rows) if r != row and self._may_read(content.arrow)]
            if config.wrong_row_rate and others and rng.random() < config.wrong_row_rate:
                row = others[int(rng.integers(len(others)))]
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
        return self._hint(pose, renderer, rgb, face, row, np.asarray(box, dtype=np.float64))

    def empty(self) -> Hint:
        size = self.config.crop_size
        return Hint(
            False, np.zeros(4), np.zeros(5, dtype=np.float32), np.zeros((size, size, 3), dtype=np.uint8)
        )

    def _hint(
        self,
        pose: np.ndarray,
        renderer: Renderer,
        rgb: np.ndarray | None,
        face: int,
        row: int,
        box: np.ndarray,
    ) -> Hint:
        cam, config = self.camera, self.config
        w, h = box[2] - box[0], box[3] - box[1]
        window = crop_window(box, config.crop_margin, cam)
        if config.crop_from == "observation":
            assert rgb is not None
            crop = observation_crop(rgb, window, config.crop_size)
        else:
            crop = sensor_crop(renderer, pose, window, config.crop_size, config.sensor_width_px)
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
        config, cam = self.config, self.camera
        found, corners, centres, normals, samples = self._arrays(place)
        if len(found) == 0:
            return None
        box = np.zeros(4)
        best = best_visible(
            corners,
            centres,
            normals,
            samples,
            float(pose[0]),
            float(pose[1]),
            float(pose[2]),
            cam.height_m,
            cam.width,
            cam.height,
            cam.focal_px,
            cam.max_depth,
            config.reading_distance,
            math.cos(math.radians(config.max_view_angle_deg)),
            config.min_image_pixels(cam),
            np.ascontiguousarray(depth),
            box,
        )
        if best < 0:
            return None
        clipped = self._clip(box)
        if clipped is None:
            return None
        face, row = (int(x) for x in found[best])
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
