import itertools
import math

import numpy as np
import pytest

from signnav.scenes.floorplan import Style
from signnav.scenes.semantics import ARROW_CLASSES, SignFace, SignRow
from signnav.scenes.textures import (
    FLOOR_PATTERNS,
    MATERIAL_NAMES,
    MATERIAL_TILE_M,
    SIGN_COLOR_RGB,
    arrow_glyph,
    glyph_box_in_face,
    material_texture,
    material_tile_m,
    sign_face_image,
    sign_face_size,
)

# Direction each arrow points, degrees counter-clockwise from image right (image up is 90).
ARROW_DIRECTION_DEG = {
    "straight": 90,
    "left": 180,
    "right": 0,
    "straight_left": 135,
    "straight_right": 45,
    "back": -90,
}


def _whiteness(image: np.ndarray) -> np.ndarray:
    gray = image.astype(np.float64).mean(axis=2)
    return gray - gray.min()


def _face(rows: tuple[SignRow, ...], labels: bool) -> SignFace:
    width, height = sign_face_size(len(rows), labels)
    return SignFace(0, 0, 0, "hanging", (0.0, 0.0, 2.4), 0.0, width, height, rows)


@pytest.mark.parametrize("name", MATERIAL_NAMES)
def test_material_textures_are_small_deterministic_rgb(name):
    style = Style()
    image = material_texture(name, style, seed=3)
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert max(image.shape[:2]) <= 512
    assert np.array_equal(image, material_texture(name, style, seed=3))
    assert name in MATERIAL_TILE_M


@pytest.mark.parametrize("pattern", FLOOR_PATTERNS)
def test_floor_follows_the_style_pattern_and_colour(pattern):
    dark = Style(floor_pattern=pattern, floor_color=(0.2, 0.2, 0.25))
    light = Style(floor_pattern=pattern, floor_color=(0.8, 0.75, 0.6))
    assert np.array_equal(material_texture("floor", dark), material_texture(pattern, dark))
    assert material_tile_m("floor", dark) == MATERIAL_TILE_M[pattern]
    assert material_texture("floor", light).mean() > material_texture("floor", dark).mean() + 60


def test_unknown_material_names_the_known_ones():
    with pytest.raises(ValueError, match="carpet"):
        material_texture("marble", Style())


@pytest.mark.parametrize("name", [*FLOOR_PATTERNS, "ceiling", "obstacle", "wall"])
def test_textures_tile_without_a_seam(name):
    image = material_texture(name, Style(floor_pattern="tiles")).astype(np.float64)
    axes = (1,) if name == "wall" else (0, 1)  # a wall texture spans 8 m: it need not repeat vertically
    for axis in axes:
        # the wrap-around edge must look like some edge inside the image (a grout line, a plank joint)
        other = 1 - axis
        steps = np.abs(np.diff(image, axis=axis)).mean(axis=(other, 2))
        seam = np.abs(np.take(image, 0, axis=axis) - np.take(image, -1, axis=axis)).mean()
        assert seam <= 1.1 * steps.max() + 1.0


def test_wall_has_dark_skirting_at_the_floor_and_accent_stripe_near_one_metre():
    style = Style(wall_color=(0.9, 0.9, 0.85), accent_color=(0.1, 0.3, 0.8))
    image = material_texture("wall", style)
    px_per_m = image.shape[0] / MATERIAL_TILE_M["wall"][1]
    skirting = image[-2].mean(axis=0)
    stripe = image[image.shape[0] - 1 - int(1.0 * px_per_m)].mean(axis=0)
    assert skirting.mean() < 0.6 * image[image.shape[0] // 2].mean()
    assert stripe[2] > stripe[0] + 80  # blue accent


def test_glyphs_are_white_on_the_sign_colour():
    for arrow in ARROW_CLASSES:
        glyph = arrow_glyph(arrow, 32)
        assert glyph.shape == (32, 32, 3) and glyph.dtype == np.uint8
        assert tuple(glyph[0, 0]) == SIGN_COLOR_RGB
        assert glyph.min(axis=2).max() >= 250


def test_glyphs_are_distinct_at_16_px():
    glyphs = {a: arrow_glyph(a, 16).astype(np.float64) for a in ARROW_CLASSES}
    for a, b in itertools.combinations(ARROW_CLASSES, 2):
        assert np.abs(glyphs[a] - glyphs[b]).mean() > 15.0, (a, b)


@pytest.mark.parametrize("size", [16, 64])
@pytest.mark.parametrize("arrow", sorted(ARROW_DIRECTION_DEG))
def test_arrows_point_the_right_way(arrow, size):
    white = _whiteness(arrow_glyph(arrow, size))
    rows, cols = np.mgrid[0:size, 0:size] + 0.5
    angle = math.radians(ARROW_DIRECTION_DEG[arrow])
    ahead = (cols - size / 2) * math.cos(angle) - (rows - size / 2) * math.sin(angle)  # image rows go down
    assert white[ahead > 0].sum() > 1.2 * white[ahead < 0].sum()


def test_left_glyph_is_heavier_on_the_left_and_straight_on_top():
    left, straight = _whiteness(arrow_glyph("left", 32)), _whiteness(arrow_glyph("straight", 32))
    assert left[:, :16].sum() > left[:, 16:].sum()
    assert straight[:16].sum() > straight[16:].sum()


def test_arrival_mark_is_round():
    white = _whiteness(arrow_glyph("arrival", 64))
    assert np.allclose(white, white.T, atol=40) and np.allclose(white, white[::-1], atol=40)
    assert white[32, 32] > 200 and white[0, 0] == 0


def test_sign_face_sizes():
    for rows in (1, 2, 4):
        for labels in (False, True):
            width, height = sign_face_size(rows, labels)
            assert 0.3 <= width <= 0.9 and height > rows * 0.2
    with pytest.raises(ValueError):
        sign_face_size(0, False)


@pytest.mark.parametrize("labels", [False, True])
def test_glyph_box_holds_the_rows_glyph(labels):
    rows = (
        SignRow("left", ("Radiology",)),
        SignRow("straight_right", ("Exit", "Cafe")),
        SignRow("back", ("Lifts",)),
    )
    face = _face(rows, labels)
    image = sign_face_image(face, px_per_m=256, labels=labels)
    assert image.shape == (round(face.height * 256), round(face.width * 256), 3)
    previous_bottom = 0.0
    for i, row in enumerate(rows):
        u0, v0, u1, v1 = glyph_box_in_face(face, i, labels=labels)
        assert 0 <= u0 < u1 <= 1 and previous_bottom <= v0 < v1 <= 1
        previous_bottom = v1
        x0, y0 = round(u0 * image.shape[1]), round(v0 * image.shape[0])
        side = min(round(u1 * image.shape[1]) - x0, round(v1 * image.shape[0]) - y0)
        crop = image[y0 : y0 + side, x0 : x0 + side].astype(np.float64)
        assert np.abs(crop - arrow_glyph(row.arrow, side)).mean() < 2.0
        if labels:
            assert u0 < 0.1
        else:
            assert (u0 + u1) / 2 == pytest.approx(0.5)
    with pytest.raises(IndexError):
        glyph_box_in_face(face, 3)


def test_labels_draw_place_names_right_of_the_glyph():
    rows = (SignRow("right", ("Radiology", "Cardiology")),)
    face = _face(rows, labels=True)
    for labels in (True, False):
        image = sign_face_image(face, labels=labels)
        height, width = image.shape[:2]
        u0, v0, u1, v1 = glyph_box_in_face(face, 0, labels=labels)
        # the row right of the glyph box, inside the margins
        bright = (
            image[int(v0 * height) : int(v1 * height), int(u1 * width) + 2 : width - 10].min(axis=2) > 200
        )
        assert bright.sum() > 100 if labels else bright.sum() == 0
