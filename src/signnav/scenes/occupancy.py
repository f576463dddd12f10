"""The ROS ``map_server`` map format: a YAML description and the PGM/PNG image it names, read as map_server
reads it.

Map frame, as ``map_server``: image row 0 is the north edge (the image top); the lower-left corner of the
lower-left pixel is at ``origin`` (x, y), and the image is rotated by ``origin`` yaw about that corner. The
centre of pixel (row r, col c) of an H-row map is at
``(ox, oy) + R(yaw) @ ((c + 0.5) * res, (H - r - 0.5) * res)``. A window of a map
(:meth:`OccupancyMap.window`) keeps that frame: its pixel (r, c) is the image's
(r + row offset, c + column offset), and H stays the whole image's.
"""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from signnav.errors import SignnavError

FREE, OCCUPIED, UNKNOWN = 0, 100, -1
MAP_MODES: tuple[str, ...] = ("trinary", "scale")
REQUIRED_YAML_KEYS: tuple[str, ...] = (
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
)
# Real maps use 0.025 to 0.1 m per pixel; finer than 5 mm or coarser than 1 m is a slip of the decimal point.
RESOLUTION_RANGE_M: tuple[float, float] = (0.005, 1.0)
# The scene's mesh stores 32-bit floats: 100 km out they keep 8 mm, 1000 km out only 6 cm.
MAX_ORIGIN_M = 1.0e5
DEFAULT_MAX_MAP_PIXELS = 100_000_000  # 10,000 x 10,000: 500 m square at 5 cm
# The formats of map_server's image reader that Pillow reads without a helper program (EPS would run
# Ghostscript on a stranger's file).
MAP_IMAGE_FORMATS: tuple[str, ...] = ("PPM", "PNG", "BMP", "TIFF", "JPEG", "GIF", "TGA", "PCX", "WEBP")
_ROWS_PER_CHUNK = 1024  # rows converted at a time, so that no full-size temporary is wider than a byte
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+")


@dataclass(frozen=True)
class OccupancyMap:
    """An occupancy grid as ``map_server`` serves it, or a window of one.

    Attributes:
        occupancy: (H, W) int8; 0 free, 100 occupied, -1 unknown (``scale`` mode adds 1..99). Row 0 is the
            north edge (the image's top row), unlike the flipped ``nav_msgs/OccupancyGrid`` data.
        resolution: metres per pixel.
        origin: (x, y, yaw) of the whole image's lower-left pixel's lower-left corner, metres and radians.
        source: the YAML file it came from, for messages and metadata ("" when built in memory).
        offset: (row, col) in the whole image of ``occupancy[0, 0]``; (0, 0) unless this is a window.
        image_shape: (H, W) of the whole image; None (the default) means ``occupancy``'s own shape.
    """

    occupancy: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    source: str = ""
    offset: tuple[int, int] = (0, 0)
    image_shape: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if np.ndim(self.occupancy) != 2:
            raise ValueError(f"OccupancyMap.occupancy must be (H, W), got shape {np.shape(self.occupancy)}")
        if not self.resolution > 0:
            raise ValueError(f"OccupancyMap.resolution must be positive, got {self.resolution}")
        if len(self.origin) != 3:
            raise ValueError(f"OccupancyMap.origin must be (x, y, yaw), got {self.origin!r}")
        if self.image_shape is None:
            object.__setattr__(self, "image_shape", tuple(self.occupancy.shape))
        ends = (self.offset[0] + self.occupancy.shape[0], self.offset[1] + self.occupancy.shape[1])
        if min(self.offset) < 0 or ends[0] > self.image_shape[0] or ends[1] > self.image_shape[1]:
            raise ValueError(
                f"OccupancyMap: a window at {self.offset} of shape {self.occupancy.shape} is not inside the "
                f"image of shape {self.image_shape}"
            )

    def window(self, rows: slice, cols: slice) -> OccupancyMap:
        """The pixels ``occupancy[rows, cols]`` (slices with start and stop) as a map in the same frame: every
        pixel keeps its world position."""
        return OccupancyMap(
            self.occupancy[rows, cols].copy(),
            self.resolution,
            self.origin,
            self.source,
            (self.offset[0] + rows.start, self.offset[1] + cols.start),
            self.image_shape,
        )

    def pixel_to_world(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """World (x, y) of (fractional) pixel positions of ``occupancy``; integer (r, c) is a pixel's centre.
        Returns (N, 2)."""
        # Whole-image pixel positions first: a window computes exactly what the whole map does.
        image_rows = np.asarray(rows, dtype=np.float64) + self.offset[0]
        image_cols = np.asarray(cols, dtype=np.float64) + self.offset[1]
        local_x = (image_cols + 0.5) * self.resolution
        local_y = (self.image_shape[0] - image_rows - 0.5) * self.resolution
        ox, oy, yaw = self.origin
        cos, sin = math.cos(yaw), math.sin(yaw)
        return np.column_stack([ox + cos * local_x - sin * local_y, oy + sin * local_x + cos * local_y])

    def world_to_pixel(self, x: float, y: float) -> tuple[float, float]:
        """Inverse of :meth:`pixel_to_world` for one point: fractional (row, col) of ``occupancy``."""
        ox, oy, yaw = self.origin
        cos, sin = math.cos(yaw), math.sin(yaw)
        dx, dy = x - ox, y - oy
        local_x, local_y = cos * dx + sin * dy, -sin * dx + cos * dy
        row = self.image_shape[0] - 0.5 - local_y / self.resolution
        return row - self.offset[0], local_x / self.resolution - 0.5 - self.offset[1]


def load_occupancy_map(
    yaml_path: str | Path,
    free_thresh: float | None = None,
    occupied_thresh: float | None = None,
    max_pixels: int = DEFAULT_MAX_MAP_PIXELS,
) -> OccupancyMap:
    """Read a ``map_server`` map: the YAML description and the image it names.

    ``free_thresh`` and ``occupied_thresh``, when given, replace the YAML's (to fix a map whose unknown grey
    falls under its free threshold without editing the file). An image of more than ``max_pixels`` pixels is
    refused from its header, before it is decoded.

    Keys: ``image`` (absolute, or relative to the YAML's folder), ``resolution`` (0.005 to 1 m per pixel),
    ``origin`` [x, y, yaw] (x and y within 100 km of 0, yaw in radians within one turn either way),
    ``negate``, ``occupied_thresh``, ``free_thresh``, and optional ``mode`` ("trinary", the default, or
    "scale"; "raw" is refused). Numbers that YAML 1.1 reads as text (``1e-2``) are read as map_server's YAML
    reader reads them. A pixel's value v (channels averaged, alpha left out) gives
    p = (255 - v) / 255, or v / 255 when ``negate`` is 1; p > occupied_thresh is occupied, p < free_thresh
    free, anything else unknown (in scale mode: floor(99 * (p - free) / (occupied - free)), unknown where
    alpha < 255).

    Raises:
        SignnavError: a missing or unreadable file, bad YAML, a missing key, an out-of-range value or an image
            too large.
    """
    path = Path(yaml_path)
    doc = read_yaml_mapping(path)
    doc = dict(doc)
    if free_thresh is not None:
        doc["free_thresh"] = free_thresh
    if occupied_thresh is not None:
        doc["occupied_thresh"] = occupied_thresh
    missing = [key for key in REQUIRED_YAML_KEYS if key not in doc]
    if missing:
        raise SignnavError(
            f"{path}: missing key(s) {', '.join(missing)} "
            f"(a map_server map needs {', '.join(REQUIRED_YAML_KEYS)})"
        )
    resolution = _resolution(doc, path)
    origin = _origin(doc, path)
    negate = doc["negate"]
    if negate not in (0, 1):  # True and False compare equal to 1 and 0
        raise SignnavError(f"{path}: negate must be 0 or 1, got {negate!r}")
    occupied_thresh, free_thresh = _number(doc, "occupied_thresh", path), _number(doc, "free_thresh", path)
    for key, value in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if not 0.0 <= value <= 1.0:
            raise SignnavError(f"{path}: {key} must be in [0, 1], got {value}")
    if free_thresh >= occupied_thresh:
        raise SignnavError(
            f"{path}: free_thresh ({free_thresh}) must be below occupied_thresh ({occupied_thresh})"
        )
    mode = doc.get("mode", "trinary")
    if mode == "raw":
        raise SignnavError(
            f"{path}: mode 'raw' is not supported (its values are not occupancy); use trinary or scale"
        )
    if mode not in MAP_MODES:
        raise SignnavError(f"{path}: mode must be one of {', '.join(MAP_MODES)}, got {mode!r}")
    if not isinstance(doc["image"], str) or not doc["image"]:
        raise SignnavError(f"{path}: image must be a file name, got {doc['image']!r}")
    value, alpha = _read_image(path.parent / doc["image"], path, max_pixels)
    occupancy = _classify(value, alpha, bool(negate), free_thresh, occupied_thresh, mode)
    return OccupancyMap(occupancy, resolution, origin, str(path))


def read_yaml_mapping(path: Path) -> dict:
    """A YAML (or JSON) file's top-level mapping; SignnavError naming the file otherwise."""
    if not path.is_file():
        raise SignnavError(f"{path}: file not found")
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as error:
        detail = " ".join(str(error).split())
        raise SignnavError(f"{path}: not valid YAML or JSON ({detail})") from None
    if not isinstance(doc, dict):
        raise SignnavError(f"{path}: expected a mapping of keys, got {type(doc).__name__}")
    return doc


def _resolution(doc: dict, path: Path) -> float:
    resolution = _number(doc, "resolution", path)
    if resolution <= 0:
        raise SignnavError(f"{path}: resolution must be positive (metres per pixel), got {resolution}")
    low, high = RESOLUTION_RANGE_M
    if not low <= resolution <= high:
        raise SignnavError(
            f"{path}: resolution must be between {low:g} and {high:g} m per pixel "
            f"(real maps use 0.025 to 0.1), got {resolution:g}"
        )
    return resolution


def _origin(doc: dict, path: Path) -> tuple[float, float, float]:
    origin = doc["origin"]
    values = [_as_number(v) for v in origin] if isinstance(origin, list) else []
    if len(values) != 3 or None in values:
        raise SignnavError(f"{path}: origin must be three numbers [x, y, yaw], got {origin!r}")
    x, y, yaw = values
    if max(abs(x), abs(y)) > MAX_ORIGIN_M:
        raise SignnavError(
            f"{path}: origin x and y must be within {MAX_ORIGIN_M:.0f} m of 0 (farther out the scene's "
            f"32-bit mesh coordinates lose centimetres; shift the origin), got {origin!r}"
        )
    if abs(yaw) > math.tau + 1e-3:  # the tolerance lets a rounded full turn (6.2832) through
        raise SignnavError(f"{path}: origin yaw is in radians and must be within [-2 pi, 2 pi], got {yaw:g}")
    return x, y, yaw


@contextlib.contextmanager
def _pillow_guard_off() -> Iterator[None]:
    """Pillow's decompression-bomb guard off: :func:`_read_image` checks its own bound on the header instead,
    with a message that says how to raise it (Pillow's warns or raises at its own 89 Mpx, with no way out)."""
    saved = Image.MAX_IMAGE_PIXELS
    Image.MAX_IMAGE_PIXELS = None
    try:
        yield
    finally:
        Image.MAX_IMAGE_PIXELS = saved


def _read_image(path: Path, yaml_path: Path, max_pixels: int) -> tuple[np.ndarray, np.ndarray | None]:
    """(H, W) uint8 channel average (rounded down as map_server) and the (H, W) uint8 alpha channel or
    None."""
    if not path.is_file():
        raise SignnavError(f"{yaml_path}: map image {path} not found")
    Image.init()  # registers every format, so that the ones this Pillow lacks can be left out
    formats = [f for f in MAP_IMAGE_FORMATS if f in Image.OPEN]
    size = "size unknown"
    try:
        with _pillow_guard_off(), Image.open(path, formats=formats) as image:
            width, height = image.size
            size = f"{width} x {height} pixels"
            if width * height > max_pixels:
                raise SignnavError(
                    f"{yaml_path}: the map image {path.name} is {size} ({_mpx(width * height)} Mpx), "
                    f"more than the {max_pixels} ({_mpx(max_pixels)} Mpx) allowed; "
                    "raise it with --max-map-pixels"
                )
            image.load()
            if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                raise SignnavError(
                    f"{path}: {image.mode} images are not supported; save the map as 8-bit grey"
                )
            if image.mode == "P":
                image = image.convert("RGBA" if "transparency" in image.info else "RGB")
            elif image.mode not in ("1", "L", "LA", "RGB", "RGBA"):
                image = image.convert("RGB")
            pixels = np.asarray(image.convert("L") if image.mode == "1" else image, dtype=np.uint8)
    except UnidentifiedImageError:
        raise SignnavError(
            f"{yaml_path}: cannot read the map image {path}: not an image in a format map_server reads "
            f"({', '.join(formats)})"
        ) from None
    except (OSError, ValueError) as error:
        detail = " ".join(str(error).split())
        raise SignnavError(f"{yaml_path}: cannot read the map image {path} ({detail})") from None
    except MemoryError:
        raise SignnavError(
            f"{yaml_path}: not enough memory to decode the map image {path.name} ({size}); "
            "crop it to the building, or use a machine with more memory"
        ) from None
    if pixels.ndim == 2:
        return pixels, None
    has_alpha = pixels.shape[2] in (2, 4)
    channels = pixels.shape[2] - has_alpha
    average = np.empty(pixels.shape[:2], dtype=np.uint8)
    for start in range(0, len(pixels), _ROWS_PER_CHUNK):
        rows = slice(start, start + _ROWS_PER_CHUNK)
        average[rows] = pixels[rows, :, :channels].sum(axis=2, dtype=np.uint16) // channels
    return average, (pixels[..., -1] if has_alpha else None)


def _classify(
    value: np.ndarray,
    alpha: np.ndarray | None,
    negate: bool,
    free_thresh: float,
    occupied_thresh: float,
    mode: str,
) -> np.ndarray:
    """(H, W) int8 occupancy of (H, W) uint8 values, through a table of the 256 levels (see
    :func:`load_occupancy_map`), a band of rows at a time."""
    level = np.arange(256, dtype=np.float64)
    p = level / 255.0 if negate else (255.0 - level) / 255.0
    table = np.full(256, UNKNOWN, dtype=np.int8)
    if mode == "scale":
        between = np.floor(99.0 * (p - free_thresh) / (occupied_thresh - free_thresh))
        table = np.clip(between, 0, 99).astype(np.int8)
    table[p > occupied_thresh] = OCCUPIED
    table[p < free_thresh] = FREE
    decided = (p > occupied_thresh) | (p < free_thresh)
    occupancy = np.empty(value.shape, dtype=np.int8)
    for start in range(0, len(value), _ROWS_PER_CHUNK):
        rows = slice(start, start + _ROWS_PER_CHUNK)
        band = occupancy[rows]
        band[...] = table[value[rows]]
        if mode == "scale" and alpha is not None:  # transparent pixels are unknown unless free or occupied
            band[(alpha[rows] < 255) & ~decided[value[rows]]] = UNKNOWN
    return occupancy


def _mpx(pixels: int) -> str:
    return f"{pixels / 1e6:.3g}"


def _number(doc: dict, key: str, path: Path) -> float:
    value = _as_number(doc[key])
    if value is None:
        raise SignnavError(f"{path}: {key} must be a number, got {doc[key]!r}")
    return value


def _as_number(value: object) -> float | None:
    """A finite number, or text that YAML 1.1 leaves unread but map_server reads as one (``5e-2``); else
    None."""
    if isinstance(value, str) and _NUMBER.fullmatch(value.strip()):
        value = float(value)
    return float(value) if is_number(value) else None


def is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
