"""Textures of a scene: tileable material images made from a floor plan's Style, and the pictures of sign
faces.

Material textures are small RGB images (``(H, W, 3)`` uint8, row 0 at the top) that tile seamlessly and span
a known size in metres, ``MATERIAL_TILE_M[name] = (width_m, height_m)``. A wall texture is tall (its bottom
row is the floor, with a skirting band and an accent stripe near 1 m) so that it does not repeat vertically
below 8 m; the door texture spans one door leaf. Everything is deterministic: the only randomness is drawn
from ``numpy.random.default_rng`` seeded with the ``seed`` argument and the material name.

Sign faces are white glyphs on a dark green board, like real wayfinding signs. A face's image has its x axis
along the face's right (``normal_heading + pi / 2``, see :mod:`signnav.geometry`) and its y axis down; its
rows are stacked top to bottom, each with an arrow glyph square (left-aligned with text labels, centred
without). :func:`glyph_box_in_face` gives where a row's glyph lies in the image, in [0, 1] face-texture
coordinates.
"""

from __future__ import annotations

import math
import zlib
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from signnav.scenes.floorplan import Style
from signnav.scenes.semantics import ARROW_CLASSES, SignFace

FLOOR_PATTERNS: tuple[str, ...] = ("tiles", "carpet", "terrazzo", "wood")
MATERIAL_NAMES: tuple[str, ...] = (
    *FLOOR_PATTERNS,
    "wall",
    "ceiling",
    "door",
    "door_frame",
    "obstacle",
    "sign_back",
)
MATERIAL_TILE_M: dict[str, tuple[float, float]] = {
    "tiles": (2.0, 2.0),
    "carpet": (1.0, 1.0),
    "terrazzo": (1.0, 1.0),
    "wood": (1.6, 1.6),
    "wall": (2.0, 8.0),
    "ceiling": (1.2, 1.2),
    "door": (1.0, 2.1),
    "door_frame": (1.0, 1.0),
    "obstacle": (1.0, 1.0),
    "sign_back": (1.0, 1.0),
}
"""Width and height in metres that one copy of each material texture covers."""

SIGN_COLOR_RGB: tuple[int, int, int] = (0, 92, 62)
GLYPH_COLOR_RGB: tuple[int, int, int] = (255, 255, 255)
SIGN_ROW_HEIGHT_M = 0.25
SIGN_MARGIN_M = 0.03
SIGN_LABELED_WIDTH_M = 0.9

_SUPERSAMPLE = 4
# An arrow pointing up in a [-1, 1] square (y up): triangular head over a shaft.
_ARROW_UP = np.array([(0, 1), (0.72, 0.1), (0.26, 0.1), (0.26, -1), (-0.26, -1), (-0.26, 0.1), (-0.72, 0.1)])
_ARROW_ANGLE_DEG = {
    "straight": 0,
    "left": 90,
    "right": -90,
    "straight_left": 45,
    "straight_right": -45,
    "back": 180,
}


# ------------------------------------------------------------------------------------------------------------
# Material textures


def material_tile_m(name: str, style: Style) -> tuple[float, float]:
    """Metres (width, height) spanned by :func:`material_texture` ``(name, style)``; "floor" is the style's
    pattern."""
    return MATERIAL_TILE_M[_resolve(name, style)]


def material_texture(name: str, style: Style, seed: int = 0) -> np.ndarray:
    """A tileable texture of material ``name`` in the colours of ``style``.

    Args:
        name: one of ``MATERIAL_NAMES``, or "floor" for the style's ``floor_pattern``.
        style: the building's colours.
        seed: varies the noise; the same seed gives the same image.

    Returns:
        (H, W, 3) uint8 image, row 0 at the top, spanning ``material_tile_m(name, style)`` metres.
    """
    name = _resolve(name, style)
    rng = np.random.default_rng([seed, zlib.crc32(name.encode())])
    return _MAKERS[name](style, rng)


def _resolve(name: str, style: Style) -> str:
    if name == "floor":
        name = style.floor_pattern
    if name not in MATERIAL_TILE_M:
        raise ValueError(f"unknown material {name!r}; known: floor, {', '.join(MATERIAL_NAMES)}")
    return name


def _rgb(color: tuple[float, float, float]) -> np.ndarray:
    return np.clip(np.asarray(color, dtype=np.float64), 0.0, 1.0) * 255.0


def _noise(rng: np.random.Generator, shape: tuple[int, int], sigma_px: tuple[float, float]) -> np.ndarray:
    """Gaussian-blurred white noise with unit standard deviation; circular blur, so it tiles."""
    white = rng.standard_normal(shape)
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.rfftfreq(shape[1])[None, :]
    gain = np.exp(-2.0 * math.pi**2 * ((sigma_px[0] * fy) ** 2 + (sigma_px[1] * fx) ** 2))
    smooth = np.fft.irfft2(np.fft.rfft2(white) * gain, s=shape)
    return smooth / max(float(smooth.std()), 1e-12)


def _to_image(rgb: np.ndarray) -> np.ndarray:
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8)


def _shade(base: np.ndarray, luminance: np.ndarray) -> np.ndarray:
    """Base colour (3,) or (H, W, 3) plus a luminance offset (H, W) in 0-255 units."""
    return base + luminance[..., None]


def _tiles(style: Style, rng: np.random.Generator) -> np.ndarray:
    size, tile = 128, 32  # 2 m, 0.5 m tiles
    base = _rgb(style.floor_color)
    per_tile = np.kron(rng.normal(1.0, 0.03, (size // tile, size // tile)), np.ones((tile, tile)))
    rgb = _shade(base * per_tile[..., None], 3.0 * _noise(rng, (size, size), (0.7, 0.7)))
    grout = (np.arange(size) % tile == 0) | (np.arange(size) % tile == tile - 1)
    rgb[grout, :] = base * 0.72
    rgb[:, grout] = base * 0.72
    return _to_image(rgb)


def _carpet(style: Style, rng: np.random.Generator) -> np.ndarray:
    size = 128
    lum = 9.0 * _noise(rng, (size, size), (0.6, 0.6)) + 5.0 * _noise(rng, (size, size), (6.0, 6.0))
    return _to_image(_shade(_rgb(style.floor_color), lum))


def _terrazzo(style: Style, rng: np.random.Generator) -> np.ndarray:
    size = 128
    base = _rgb(style.floor_color)
    rgb = _shade(np.broadcast_to(base, (size, size, 3)).copy(), 3.0 * _noise(rng, (size, size), (0.8, 0.8)))
    chips = [
        base * 0.55,
        np.minimum(base * 1.25 + 20, 255),
        0.5 * base + 0.5 * _rgb(style.accent_color),
        base * 0.8,
    ]
    for color in chips:
        rgb[_noise(rng, (size, size), (1.2, 1.2)) > 2.3] = color
    return _to_image(rgb)


def _wood(style: Style, rng: np.random.Generator) -> np.ndarray:
    size, plank_w, plank_len = 128, 16, 64  # 1.6 m; planks 0.2 m x 0.8 m
    base = _rgb(style.floor_color)
    rows = size // plank_w
    offsets = rng.integers(0, plank_len // 8, rows) * 8
    shades = rng.normal(1.0, 0.06, (rows, size // plank_len + 1))
    y, x = np.mgrid[0:size, 0:size]
    row = y // plank_w
    along = (x - offsets[row]) % size
    shade = shades[row, along // plank_len]
    rgb = _shade(base * shade[..., None], 9.0 * _noise(rng, (size, size), (0.5, 14.0)))
    joint = (y % plank_w == 0) | (along % plank_len == 0)
    rgb[joint] = base * 0.6
    return _to_image(rgb)


def _wall(style: Style, rng: np.random.Generator) -> np.ndarray:
    px_per_m = 64
    width, height = int(2.0 * px_per_m), int(8.0 * px_per_m)
    lum = 2.5 * _noise(rng, (height, width), (1.5, 1.5)) + 2.0 * _noise(rng, (height, width), (10.0, 10.0))
    rgb = _shade(np.broadcast_to(_rgb(style.wall_color), (height, width, 3)).copy(), lum)
    z = (height - 0.5 - np.arange(height)) / px_per_m  # pixel-centre height above the floor
    rgb[z < 0.10] = _rgb(style.wall_color) * 0.5
    rgb[(z > 0.95) & (z < 1.05)] = _rgb(style.accent_color)
    return _to_image(rgb)


def _ceiling(style: Style, rng: np.random.Generator) -> np.ndarray:
    size, panel = 128, 64  # 1.2 m, 0.6 m panels
    base = _rgb(style.ceiling_color)
    rgb = _shade(np.broadcast_to(base, (size, size, 3)).copy(), 4.0 * _noise(rng, (size, size), (0.7, 0.7)))
    grid = (np.arange(size) % panel == 0) | (np.arange(size) % panel == panel - 1)
    rgb[grid, :] = base * 0.8
    rgb[:, grid] = base * 0.8
    return _to_image(rgb)


def _door(style: Style, rng: np.random.Generator) -> np.ndarray:
    width, height = 128, 256  # one leaf, 1.0 m x 2.1 m
    base = _rgb(style.door_color)
    rgb = _shade(
        np.broadcast_to(base, (height, width, 3)).copy(), 7.0 * _noise(rng, (height, width), (12.0, 0.6))
    )
    frame = 7
    rgb[:frame] = rgb[:, :frame] = rgb[:, -frame:] = base * 0.55
    rgb[frame : frame + 2, frame:-frame] = rgb[frame:, frame : frame + 2] = base * 0.8
    rgb[-int(0.2 / 2.1 * height) :, frame + 2 : -frame] = (150, 150, 155)  # kick plate
    handle_row = int(height * (1.0 - 1.0 / 2.1))  # 1.0 m above the floor
    rgb[handle_row - 10 : handle_row + 10, width - 27 : width - 19] = (170, 170, 175)  # rosette
    rgb[handle_row - 3 : handle_row + 3, width - 46 : width - 19] = (205, 205, 210)  # lever
    return _to_image(rgb)


def _door_frame(style: Style, rng: np.random.Generator) -> np.ndarray:
    lum = 3.0 * _noise(rng, (64, 64), (1.0, 1.0))
    return _to_image(_shade(_rgb(style.door_color) * 0.55, lum))


def _obstacle(style: Style, rng: np.random.Generator) -> np.ndarray:
    lum = 4.0 * _noise(rng, (64, 64), (0.8, 0.8)) + 3.0 * _noise(rng, (64, 64), (6.0, 6.0))
    return _to_image(_shade(_rgb(style.obstacle_color), lum))


def _sign_back(style: Style, rng: np.random.Generator) -> np.ndarray:
    return np.full((8, 8, 3), 70, dtype=np.uint8)


_MAKERS = {
    "tiles": _tiles,
    "carpet": _carpet,
    "terrazzo": _terrazzo,
    "wood": _wood,
    "wall": _wall,
    "ceiling": _ceiling,
    "door": _door,
    "door_frame": _door_frame,
    "obstacle": _obstacle,
    "sign_back": _sign_back,
}


# ------------------------------------------------------------------------------------------------------------
# Sign glyphs and faces


def arrow_glyph(arrow: str, size_px: int) -> np.ndarray:
    """A white, antialiased glyph of arrow class ``arrow`` on the sign colour.

    straight points up, left and right sideways, straight_left / straight_right up at 45 degrees, back down;
    arrival is a disc inside a ring.

    Returns:
        (size_px, size_px, 3) uint8 image.
    """
    if arrow not in ARROW_CLASSES:
        raise ValueError(f"arrow must be one of {ARROW_CLASSES}, got {arrow!r}")
    if size_px < 1:
        raise ValueError(f"size_px must be positive, got {size_px}")
    return _arrow_glyph_cached(arrow, int(size_px)).copy()


@lru_cache(maxsize=256)
def _arrow_glyph_cached(arrow: str, size_px: int) -> np.ndarray:
    side = size_px * _SUPERSAMPLE
    mask = Image.new("L", (side, side), 0)
    draw = ImageDraw.Draw(mask)
    centre, radius = side / 2.0, 0.40 * side
    if arrow == "arrival":
        for r_frac, fill in ((0.92, 255), (0.70, 0), (0.42, 255)):
            r = r_frac * radius
            draw.ellipse((centre - r, centre - r, centre + r, centre + r), fill=fill)
    else:
        angle = math.radians(_ARROW_ANGLE_DEG[arrow])
        rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
        xy = _ARROW_UP @ rotation.T * radius
        draw.polygon([(centre + x, centre - y) for x, y in xy], fill=255)  # image y runs down
    alpha = (
        np.asarray(mask.resize((size_px, size_px), Image.Resampling.BOX), dtype=np.float64)[..., None] / 255.0
    )
    rgb = (1.0 - alpha) * np.array(SIGN_COLOR_RGB) + alpha * np.array(GLYPH_COLOR_RGB)
    result = _to_image(rgb)
    result.flags.writeable = False
    return result


def sign_face_size(rows: int, labels: bool) -> tuple[float, float]:
    """(width, height) in metres of a face with ``rows`` rows: square glyph rows, wider with text labels."""
    if rows < 1:
        raise ValueError(f"a sign face needs at least one row, got {rows}")
    height = rows * SIGN_ROW_HEIGHT_M + 2.0 * SIGN_MARGIN_M
    width = SIGN_LABELED_WIDTH_M if labels else SIGN_ROW_HEIGHT_M + 2.0 * SIGN_MARGIN_M
    return width, height


def glyph_box_in_face(
    face: SignFace, row_index: int, labels: bool = False
) -> tuple[float, float, float, float]:
    """Where row ``row_index``'s arrow glyph lies in :func:`sign_face_image` ``(face, labels=labels)``.

    Returns:
        (u0, v0, u1, v1) in [0, 1]: u left to right (as a reader sees the face), v top to bottom.
    """
    if not 0 <= row_index < len(face.rows):
        raise IndexError(f"sign face {face.index} has {len(face.rows)} rows, no row {row_index}")
    x0, y0, x1, y1 = _glyph_boxes_m(face.width, face.height, len(face.rows), labels)[row_index]
    return x0 / face.width, y0 / face.height, x1 / face.width, y1 / face.height


def _glyph_boxes_m(
    width: float, height: float, rows: int, labels: bool
) -> list[tuple[float, float, float, float]]:
    """Glyph squares (x0, y0, x1, y1) in metres from the face's top-left corner, one per row."""
    margin = _margin_m(width, height)
    row_h = (height - 2.0 * margin) / max(rows, 1)
    side = min(row_h, width - 2.0 * margin)
    x0 = margin if labels else (width - side) / 2.0
    boxes = []
    for i in range(rows):
        y0 = margin + i * row_h + (row_h - side) / 2.0
        boxes.append((x0, y0, x0 + side, y0 + side))
    return boxes


def _margin_m(width: float, height: float) -> float:
    return min(SIGN_MARGIN_M, 0.1 * min(width, height))


def sign_face_image(face: SignFace, px_per_m: float = 256, labels: bool = False) -> np.ndarray:
    """The picture on ``face``: its rows top to bottom, each an arrow glyph and, with ``labels``, place names.

    Args:
        face: the sign face; its width and height set the image size.
        px_per_m: resolution.
        labels: draw the place names to the right of each glyph (the paper's signs carry arrows only).

    Returns:
        (H, W, 3) uint8 image with H = round(height * px_per_m), W = round(width * px_per_m); x runs along
        the face's right as a reader sees it, y runs down.
    """
    width_px = max(1, round(face.width * px_per_m))
    height_px = max(1, round(face.height * px_per_m))
    image = Image.new("RGB", (width_px, height_px), SIGN_COLOR_RGB)
    draw = ImageDraw.Draw(image)
    sx, sy = width_px / face.width, height_px / face.height
    border = max(1, round(0.008 * px_per_m))
    draw.rectangle((0, 0, width_px - 1, height_px - 1), outline=(200, 210, 205), width=border)
    boxes = _glyph_boxes_m(face.width, face.height, len(face.rows), labels)
    margin = _margin_m(face.width, face.height)
    for i, (row, (x0, y0, x1, y1)) in enumerate(zip(face.rows, boxes, strict=True)):
        px0, py0 = round(x0 * sx), round(y0 * sy)
        side = max(1, min(round(x1 * sx) - px0, round(y1 * sy) - py0))
        image.paste(Image.fromarray(arrow_glyph(row.arrow, side)), (px0, py0))
        if labels:
            if i > 0:
                y = round(y0 * sy)
                draw.line((round(margin * sx), y, width_px - round(margin * sx), y), fill=(128, 174, 158))
            text_box = (round((x1 + margin) * sx), py0, width_px - round(margin * sx), py0 + side)
            _draw_labels(draw, row.places, text_box)
    return np.asarray(image, dtype=np.uint8).copy()


def _draw_labels(draw: ImageDraw.ImageDraw, places: tuple[str, ...], box: tuple[int, int, int, int]) -> None:
    """Place names one per line, vertically centred in ``box``; shrunk, then cut with an ellipsis, to fit."""
    x0, y0, x1, y1 = box
    if not places or x1 - x0 < 4 or y1 - y0 < 4:
        return
    height = y1 - y0
    lines = list(places)
    font_px = max(6, min(round(0.36 * height), int(height / (1.25 * len(lines)))))
    max_lines = max(1, int(height / (1.25 * font_px)))
    if len(lines) > max_lines:
        lines = [*lines[: max_lines - 1], f"+{len(lines) - max_lines + 1} more"]
    font = _font(font_px)
    line_h = 1.25 * font_px
    top = y0 + (height - line_h * len(lines)) / 2.0
    for k, text in enumerate(lines):
        draw.text((x0, top + k * line_h), _fit(draw, text, font, x1 - x0), fill=GLYPH_COLOR_RGB, font=font)


@lru_cache(maxsize=32)
def _font(size_px: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size_px)
    except (TypeError, ValueError, OSError):  # Pillow < 10.1 or no FreeType: the fixed bitmap font
        return ImageFont.load_default()


def _fit(draw: ImageDraw.ImageDraw, text: str, font: ImageFont.ImageFont, width_px: int) -> str:
    if draw.textlength(text, font=font) <= width_px:
        return text
    while text and draw.textlength(text + "\u2026", font=font) > width_px:
        text = text[:-1]
    return text + "\u2026"
