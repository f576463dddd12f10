"""The ROS ``map_server`` map format: a YAML description and the PGM/PNG image it names, read as map_server reads it.

Map frame, as ``map_server``: image row 0 is the north edge (the image top); the lower-left corner of the
lower-left pixel is at ``origin`` (x, y), and the image is rotated by ``origin`` yaw about that corner. The centre
of pixel (row r, col c) of an H-row map is at ``(ox, oy) + R(yaw) @ ((c + 0.5) * res, (H - r - 0.5) * res)``.
"""

from __future__ import annotations

import math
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


@dataclass(frozen=True)
class OccupancyMap:
    """An occupancy grid as ``map_server`` serves it.

    Attributes:
        occupancy: (H, W) int8; 0 free, 100 occupied, -1 unknown (``scale`` mode adds 1..99). Row 0 is the
            north edge (the image's top row), unlike the flipped ``nav_msgs/OccupancyGrid`` data.
        resolution: metres per pixel.
        origin: (x, y, yaw) of the lower-left pixel's lower-left corner, metres and radians.
        source: the YAML file it came from, for messages and metadata ("" when built in memory).
    """

    occupancy: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    source: str = ""

    def __post_init__(self) -> None:
        if np.ndim(self.occupancy) != 2:
            raise ValueError(f"OccupancyMap.occupancy must be (H, W), got shape {np.shape(self.occupancy)}")
        if not self.resolution > 0:
            raise ValueError(f"OccupancyMap.resolution must be positive, got {self.resolution}")
        if len(self.origin) != 3:
            raise ValueError(f"OccupancyMap.origin must be (x, y, yaw), got {self.origin!r}")

    def pixel_to_world(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """World (x, y) of (fractional) pixel positions; integer (r, c) is a pixel's centre. Returns (N, 2)."""
        height = self.occupancy.shape[0]
        local_x = (np.asarray(cols, dtype=np.float64) + 0.5) * self.resolution
        local_y = (height - np.asarray(rows, dtype=np.float64) - 0.5) * self.resolution
        ox, oy, yaw = self.origin
        cos, sin = math.cos(yaw), math.sin(yaw)
        return np.column_stack([ox + cos * local_x - sin * local_y, oy + sin * local_x + cos * local_y])

    def world_to_pixel(self, x: float, y: float) -> tuple[float, float]:
        """Inverse of :meth:`pixel_to_world` for one point: fractional (row, col)."""
        ox, oy, yaw = self.origin
        cos, sin = math.cos(yaw), math.sin(yaw)
        dx, dy = x - ox, y - oy
        local_x, local_y = cos * dx + sin * dy, -sin * dx + cos * dy
        height = self.occupancy.shape[0]
        return height - 0.5 - local_y / self.resolution, local_x / self.resolution - 0.5


def load_occupancy_map(
    yaml_path: str | Path, free_thresh: float | None = None, occupied_thresh: float | None = None
) -> OccupancyMap:
    """Read a ``map_server`` map: the YAML description and the image it names.

    ``free_thresh`` and ``occupied_thresh``, when given, replace the YAML's (to fix a map whose unknown grey
    falls under its free threshold without editing the file).

    Keys: ``image`` (absolute, or relative to the YAML's folder), ``resolution``, ``origin`` [x, y, yaw],
    ``negate``, ``occupied_thresh``, ``free_thresh``, and optional ``mode`` ("trinary", the default, or
    "scale"; "raw" is refused). A pixel's value v (channels averaged, alpha left out) gives
    p = (255 - v) / 255, or v / 255 when ``negate`` is 1; p > occupied_thresh is occupied, p < free_thresh free,
    anything else unknown (in scale mode: floor(99 * (p - free) / (occupied - free)), unknown where alpha < 255).

    Raises:
        SignnavError: a missing or unreadable file, bad YAML, a missing key or an out-of-range value.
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
            f"{path}: missing key(s) {', '.join(missing)} (a map_server map needs {', '.join(REQUIRED_YAML_KEYS)})"
        )
    resolution = _number(doc, "resolution", path)
    if resolution <= 0:
        raise SignnavError(f"{path}: resolution must be positive (metres per pixel), got {resolution}")
    origin = doc["origin"]
    if not isinstance(origin, list) or len(origin) != 3 or not all(is_number(v) for v in origin):
        raise SignnavError(f"{path}: origin must be [x, y, yaw], got {origin!r}")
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
    value, alpha = _read_image(path.parent / doc["image"], path)
    p = value / 255.0 if negate else (255.0 - value) / 255.0
    occupancy = np.full(value.shape, UNKNOWN, dtype=np.int8)
    if mode == "scale":
        between = np.floor(99.0 * (p - free_thresh) / (occupied_thresh - free_thresh))
        occupancy = np.clip(between, 0, 99).astype(np.int8)
        if alpha is not None:
            occupancy[alpha < 255] = UNKNOWN
    occupancy[p > occupied_thresh] = OCCUPIED
    occupancy[p < free_thresh] = FREE
    ox, oy, yaw = (float(v) for v in origin)
    return OccupancyMap(occupancy, resolution, (ox, oy, yaw), str(path))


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


def _read_image(path: Path, yaml_path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(H, W) channel average (float, 0..255, rounded down as map_server) and the alpha channel or None."""
    if not path.is_file():
        raise SignnavError(f"{yaml_path}: map image {path} not found")
    try:
        with Image.open(path) as image:
            image.load()
            if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                raise SignnavError(
                    f"{path}: {image.mode} images are not supported; save the map as 8-bit grey"
                )
            if image.mode == "P":
                image = image.convert("RGBA" if "transparency" in image.info else "RGB")
            elif image.mode not in ("1", "L", "LA", "RGB", "RGBA"):
                image = image.convert("RGB")
            pixels = np.asarray(image.convert("L") if image.mode == "1" else image, dtype=np.int32)
    except (OSError, UnidentifiedImageError, ValueError, Image.DecompressionBombError) as error:
        detail = " ".join(str(error).split())
        raise SignnavError(f"{yaml_path}: cannot read the map image {path} ({detail})") from None
    if pixels.ndim == 2:
        return pixels.astype(np.float64), None
    has_alpha = pixels.shape[2] in (2, 4)
    colour = pixels[..., :-1] if has_alpha else pixels
    average = colour.sum(axis=2) // colour.shape[2]
    return average.astype(np.float64), (pixels[..., -1] if has_alpha else None)


def _number(doc: dict, key: str, path: Path) -> float:
    if not is_number(doc[key]):
        raise SignnavError(f"{path}: {key} must be a number, got {doc[key]!r}")
    return float(doc[key])


def is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
