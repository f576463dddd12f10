"""The hint: which arrow the agent is given, from where, and whether it can be read.

Poses are put by hand in front of a sign's glyph, along the face's normal and facing it. A crop is read by
comparing its binarised glyph with the binarised templates of every arrow class
(:func:`signnav.scenes.textures.arrow_glyph`); the true class must match best.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from shapely.geometry import box

from signnav.datasets import read_manifest
from signnav.geometry import heading_vector, wrap_angle
from signnav.scenes.floorplan import FloorPlan, Obstacle, Place
from signnav.scenes.io import load_scene
from signnav.scenes.semantics import ARROW_CLASSES, Scene, SignFace, SignRow
from signnav.scenes.textures import arrow_glyph
from signnav.signage.world import load_world
from signnav.sim.camera import CameraConfig
from signnav.sim.crops import resize
from signnav.sim.hints import Hint, HintConfig, HintFinder
from signnav.sim.render_fast import FastRenderer
from signnav.sim.render_mesh import MeshRenderer

CAMERA = CameraConfig()
READING_M = 2.5  # how far in front of a glyph the camera stands


class Setup:
    """A scene's renderer and hint finder."""

    def __init__(self, scene: Scene, config: HintConfig | None = None) -> None:
        self.scene = scene
        self.renderer = FastRenderer(scene, CAMERA)
        self.finder = HintFinder(scene, CAMERA, config)

    def find(self, pose: np.ndarray, place: str, rng: np.random.Generator | None = None) -> Hint:
        _, depth = self.renderer.render(pose)
        return self.finder.find(pose, place, depth, self.renderer, rng)

    def in_front(self, face: SignFace, row: int, distance: float = READING_M) -> np.ndarray:
        """The pose ``distance`` in front of the glyph of ``row`` on ``face``, facing it."""
        centre = self.finder.glyph_corners(face.index, row).mean(axis=0)
        xy = centre[:2] + distance * heading_vector(face.normal_heading)
        return np.array([xy[0], xy[1], wrap_angle(face.normal_heading + math.pi)])


def _reads_as(crop: np.ndarray, margin: float = HintConfig().crop_margin) -> str:
    """The arrow class whose template best matches the glyph in a hint crop (white on dark green)."""
    size = crop.shape[0]
    lo = round(size * margin / (1 + 2 * margin))  # the glyph's box inside the crop's margin
    gray = crop[lo : size - lo, lo : size - lo].astype(np.float64).mean(axis=2)
    seen = (gray > 0.5 * (gray.min() + gray.max())).ravel().astype(np.float64)
    scores = {}
    for arrow in ARROW_CLASSES:
        template = (arrow_glyph(arrow, size - 2 * lo).mean(axis=2) > 128).ravel().astype(np.float64)
        scores[arrow] = float(np.corrcoef(seen, template)[0, 1]) if seen.std() > 0 else -1.0
    return max(scores, key=scores.get)


def _covered(face: SignFace, faces: tuple[SignFace, ...]) -> bool:
    """Whether another face lies over ``face`` in the same plane (so that one hides part of the other)."""
    normal = heading_vector(face.normal_heading)
    along = np.array([-normal[1], normal[0]])
    for other in faces:
        offset = np.subtract(other.center, face.center)
        if other is face or math.cos(other.normal_heading - face.normal_heading) < 0.9:
            continue
        if (
            abs(offset[:2] @ normal) < 0.1
            and abs(offset[:2] @ along) < (face.width + other.width) / 2
            and abs(offset[2]) < (face.height + other.height) / 2
        ):
            return True
    return False


@pytest.fixture(scope="module")
def building(small_building_world) -> Setup:
    return Setup(small_building_world.scene)


@pytest.fixture(scope="module")
def junction_sign(building: Setup) -> SignFace:
    """The hanging sign at the stub's T junction (x = 6) that walkers coming from the west read."""
    faces = [
        f for f in building.scene.sign_faces if f.mount == "hanging" and math.cos(f.normal_heading) < -0.9
    ]
    face = min(faces, key=lambda f: math.hypot(f.center[0] - 5.0, f.center[1] - 1.2))
    assert len(face.rows) >= 3
    return face


def _lone_sign_scene(obstacles: tuple[Obstacle, ...] = ()) -> Scene:
    """A 12 m x 4 m hall with one hanging sign at (10, 2), facing west, its one row 'left' for 'Goal'."""
    plan = FloorPlan(
        name="lone-sign",
        kind="office",
        free_space=box(0, 0, 12, 4),
        obstacles=obstacles,
        places=(Place("Goal", "named", (11.0, 2.0)), Place("Elsewhere", "named", (1.0, 2.0))),
    )
    face = SignFace(
        0, None, None, "hanging", (10.0, 2.0, 2.0), math.pi, 0.31, 0.31, (SignRow("left", ("Goal",)),)
    )
    return Scene(plan, sign_faces=(face,))


def test_in_front_of_a_sign_the_hint_is_its_glyph(building: Setup, junction_sign: SignFace) -> None:
    row = 1
    pose = building.in_front(junction_sign, row)
    hint = building.find(pose, junction_sign.rows[row].places[0])
    assert hint.visible and (hint.face, hint.row) == (junction_sign.index, row)
    u, v, _ = CAMERA.project(pose, building.finder.glyph_corners(junction_sign.index, row).mean(axis=0))
    x0, y0, x1, y1 = hint.box
    assert x0 < u < x1 and y0 < v < y1
    w, h = CAMERA.width, CAMERA.height
    expected = [x0 / w, y0 / h, x1 / w, y1 / h, (x1 - x0) * (y1 - y0) / (w * h)]
    assert hint.feature.dtype == np.float32
    assert hint.feature == pytest.approx(np.array(expected, dtype=np.float32), rel=1e-6)
    assert hint.crop.shape == (64, 64, 3) and hint.crop.dtype == np.uint8
    gray = hint.crop.mean(axis=2)
    assert (gray > 180).mean() > 0.1 and (gray < 100).mean() > 0.3  # a white glyph on the dark board
    assert _reads_as(hint.crop) == junction_sign.rows[row].arrow


def test_the_mesh_renderer_gives_the_same_hint(building: Setup, junction_sign: SignFace) -> None:
    pose = building.in_front(junction_sign, 0)
    place = junction_sign.rows[0].places[0]
    mesh = MeshRenderer.from_scene(building.scene, CAMERA)
    _, depth = mesh.render(pose)
    by_mesh = building.finder.find(pose, place, depth, mesh)
    by_fast = building.find(pose, place)
    assert (by_mesh.visible, by_mesh.face, by_mesh.row) == (by_fast.visible, by_fast.face, by_fast.row)
    assert by_mesh.box == pytest.approx(by_fast.box)
    assert np.abs(by_mesh.crop.astype(np.int16) - by_fast.crop.astype(np.int16)).mean() < 3.0


def _assert_no_hint(hint: Hint) -> None:
    assert not hint.visible and hint.face is None and hint.row is None
    assert not hint.box.any() and not hint.feature.any()
    assert hint.crop.shape == (64, 64, 3) and not hint.crop.any()


def test_turned_away_or_behind_the_sign_there_is_no_hint(building: Setup, junction_sign: SignFace) -> None:
    lone = Setup(_lone_sign_scene())
    assert lone.find(np.array([7.0, 2.0, 0.0]), "Goal").visible
    _assert_no_hint(lone.find(np.array([7.0, 2.0, math.pi]), "Goal"))  # turned away
    _assert_no_hint(lone.find(np.array([11.5, 2.0, math.pi]), "Goal"))  # behind it, looking at its back
    # In the building, turned away from the junction sign one may read another, never that one.
    place = junction_sign.rows[0].places[0]
    pose = building.in_front(junction_sign, 0)
    assert building.find(pose + [0.0, 0.0, math.pi], place).face != junction_sign.index
    behind = building.in_front(junction_sign, 0, distance=-READING_M)
    behind[2] = junction_sign.normal_heading
    assert building.find(behind, place).face != junction_sign.index


def test_beyond_the_reading_distance_there_is_no_hint(small_building_world, junction_sign: SignFace) -> None:
    place = junction_sign.rows[0].places[0]
    near = Setup(small_building_world.scene, HintConfig(reading_distance=3.0))
    far = Setup(small_building_world.scene, HintConfig(reading_distance=2.0))
    pose = near.in_front(junction_sign, 0)  # 2.5 m across, about 2.7 m to the glyph (it hangs high)
    assert near.find(pose, place).visible
    _assert_no_hint(far.find(pose, place))


def test_a_pillar_between_hides_the_sign_and_a_bench_does_not() -> None:
    pose = np.array([7.0, 2.0, 0.0])  # 3 m in front of the sign, facing it
    assert Setup(_lone_sign_scene()).find(pose, "Goal").visible
    pillar = Obstacle("pillar", box(8.2, 1.7, 8.8, 2.3), 3.0)
    _assert_no_hint(Setup(_lone_sign_scene((pillar,))).find(pose, "Goal"))
    bench = Obstacle("bench", box(8.0, 1.8, 9.0, 2.2), 0.45)
    assert Setup(_lone_sign_scene((bench,))).find(pose, "Goal").visible


def test_a_face_that_does_not_serve_the_place_is_not_read() -> None:
    setup = Setup(_lone_sign_scene())
    pose = np.array([7.0, 2.0, 0.0])
    assert setup.find(pose, "Goal").visible
    _assert_no_hint(setup.find(pose, "Elsewhere"))


def test_every_hint_seen_serves_its_place(building: Setup, small_building_world) -> None:
    grid = small_building_world.grid
    rng = np.random.default_rng(4)
    cells = np.argwhere(grid.navigable)
    places = [p.name for p in building.scene.plan.places]
    seen = 0
    for cell in cells[rng.choice(len(cells), 40, replace=False)]:
        pose = np.array([*grid.to_world(cell), rng.uniform(-math.pi, math.pi)])
        _, depth = building.renderer.render(pose)
        for place in places:
            hint = building.finder.find(pose, place, depth, building.renderer)
            if not hint.visible:
                _assert_no_hint(hint)
                continue
            seen += 1
            assert place in building.scene.sign_faces[hint.face].rows[hint.row].places
            x0, y0, x1, y1 = hint.box
            assert 0 <= x0 < x1 <= CAMERA.width and 0 <= y0 < y1 <= CAMERA.height
    assert seen > 0


@pytest.fixture(scope="module")
def front_readings(small_building_world, tiny_dataset: Path) -> list[tuple[str, int, int, str, str, bool]]:
    """(scene, face, row, arrow, read as, covered) for every glyph that is the hint seen from in front of it,
    in the small building and in every scene of the tiny dataset."""
    worlds = [small_building_world]
    for entry in read_manifest(tiny_dataset)["scenes"]:
        worlds.append(load_world(load_scene(tiny_dataset / "scenes" / f"{entry['id']}.json")))
    readings = []
    for world in worlds:
        setup = Setup(world.scene)
        for face in world.scene.sign_faces:
            for row, content in enumerate(face.rows):
                pose = setup.in_front(face, row)
                if not world.grid.is_navigable(pose[:2]):
                    continue
                hint = setup.find(pose, content.places[0])
                if (hint.face, hint.row) != (face.index, row):  # a nearer sign, or a pillar, is in the way
                    continue
                covered = _covered(face, world.scene.sign_faces)
                readings.append(
                    (world.scene.scene_id, face.index, row, content.arrow, _reads_as(hint.crop), covered)
                )
    return readings


def test_the_crop_shows_the_arrow_of_its_row(front_readings) -> None:
    uncovered = [r for r in front_readings if not r[5]]
    assert len(uncovered) > 100
    assert {r[3] for r in uncovered} == set(ARROW_CLASSES)  # every class was read
    misread = [r for r in uncovered if r[3] != r[4]]
    assert not misread


def test_no_sign_covers_the_glyph_a_hint_reads(front_readings) -> None:
    covered = [r for r in front_readings if r[5]]
    misread = [r for r in front_readings if r[3] != r[4]]
    assert not covered and not misread


def test_a_certain_miss_is_never_visible(small_building_world, junction_sign: SignFace) -> None:
    setup = Setup(small_building_world.scene, HintConfig(miss_rate=1.0))
    pose = setup.in_front(junction_sign, 0)
    place = junction_sign.rows[0].places[0]
    rng = np.random.default_rng(0)
    for _ in range(20):
        _assert_no_hint(setup.find(pose, place, rng))


def test_box_jitter_moves_the_box_inside_the_image(small_building_world, junction_sign: SignFace) -> None:
    clean = Setup(small_building_world.scene)
    noisy = Setup(small_building_world.scene, HintConfig(box_jitter=0.5))
    place = junction_sign.rows[0].places[0]
    centred = clean.in_front(junction_sign, 0)
    # Turned 40 degrees, the glyph stands near the right edge: jitter must not push the box out of the image.
    for pose in (centred, centred + [0.0, 0.0, math.radians(40)]):
        truth = clean.find(pose, place)
        assert truth.visible
        size = truth.box[2] - truth.box[0]
        hints = [noisy.find(pose, place, np.random.default_rng(seed)) for seed in range(10)]
        visible = [hint for hint in hints if hint.visible]  # a box jittered to nothing is dropped
        assert len(visible) >= 5
        for hint in visible:
            x0, y0, x1, y1 = hint.box
            assert 0 <= x0 < x1 <= CAMERA.width and 0 <= y0 < y1 <= CAMERA.height
            assert not np.allclose(hint.box, truth.box)
            assert np.abs(hint.box - truth.box).max() < 3 * size
            assert hint.feature[:4] == pytest.approx([x0 / 128, y0 / 128, x1 / 128, y1 / 128], rel=1e-5)


def test_same_seed_same_hint(small_building_world, junction_sign: SignFace) -> None:
    config = HintConfig(miss_rate=0.3, box_jitter=0.2, wrong_row_rate=0.3)
    setup = Setup(small_building_world.scene, config)
    pose = setup.in_front(junction_sign, 0)
    place = junction_sign.rows[0].places[0]
    first = [setup.find(pose, place, np.random.default_rng(s)) for s in range(8)]
    again = [
        Setup(small_building_world.scene, config).find(pose, place, np.random.default_rng(s))
        for s in range(8)
    ]
    for a, b in zip(first, again, strict=True):
        assert (a.visible, a.face, a.row) == (b.visible, b.face, b.row)
        assert a.box.tobytes() == b.box.tobytes() and a.crop.tobytes() == b.crop.tobytes()
    assert len({h.box.tobytes() for h in first}) > 2  # and the seeds do differ


def test_reading_the_wrong_row_gives_that_rows_box_and_crop(
    small_building_world, junction_sign: SignFace
) -> None:
    setup = Setup(small_building_world.scene, HintConfig(wrong_row_rate=1.0))
    pose = setup.in_front(junction_sign, 1)
    true_row = 1
    hint = setup.find(pose, junction_sign.rows[true_row].places[0], np.random.default_rng(1))
    assert hint.visible and hint.face == junction_sign.index and hint.row != true_row
    u, v, _ = CAMERA.project(pose, setup.finder.glyph_corners(junction_sign.index, hint.row).mean(axis=0))
    assert hint.box[0] < u < hint.box[2] and hint.box[1] < v < hint.box[3]
    assert _reads_as(hint.crop) == junction_sign.rows[hint.row].arrow


@pytest.mark.parametrize(
    "field,value",
    [("crop_size", 4), ("reading_distance", 0.0), ("miss_rate", 1.5), ("max_view_angle_deg", 120.0)],
)
def test_a_bad_hint_config_names_its_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        HintConfig(**{field: value})


# -- the sensor the crop is cut from -------------------------------------------------------------------------


class _Recording:
    """A renderer that notes the sizes it is asked to render windows at."""

    def __init__(self, renderer: FastRenderer) -> None:
        self.renderer, self.camera, self.sizes = renderer, renderer.camera, []

    def render(self, pose, window=None, size=None):
        if window is not None:
            self.sizes.append(size)
        return self.renderer.render(pose, window, size)


def _detail_lost(crop: np.ndarray, pixels: int) -> float:
    """Mean change (levels of 255) of a crop shrunk to ``pixels`` across and grown back: what it holds beyond
    that many pixels."""
    back = resize(resize(crop, pixels), crop.shape[0])
    return float(np.abs(back.astype(np.int16) - crop.astype(np.int16)).mean())


def test_a_far_sign_from_a_coarse_sensor_gives_a_blurred_crop() -> None:
    scene = _lone_sign_scene()
    pose = np.array([5.5, 2.0, 0.0])  # 4.5 m from the glyph: about 3.5 px of the 128 px image
    sharp = Setup(scene).find(pose, "Goal")
    coarse = Setup(scene, HintConfig(sensor_width_px=128, min_sensor_pixels=3.0)).find(pose, "Goal")
    assert sharp.visible and coarse.visible
    assert np.array_equal(sharp.box, coarse.box)  # the box is in the agent's image either way
    side = round(1.2 * (sharp.box[2] - sharp.box[0]))  # the crop's window on the 128 px sensor
    assert _detail_lost(coarse.crop, side) < 5.0  # no more than the coarse sensor's pixels hold
    assert _detail_lost(sharp.crop, side) > 3 * _detail_lost(coarse.crop, side)
    assert _reads_as(sharp.crop) == "left"


def test_the_window_is_rendered_at_the_sensors_pixel_count() -> None:
    scene = _lone_sign_scene()
    setup = Setup(scene)
    recording = _Recording(setup.renderer)
    far, near = np.array([5.5, 2.0, 0.0]), np.array([8.5, 2.0, 0.0])
    for pose in (far, near):
        _, depth = setup.renderer.render(pose)
        hint = setup.finder.find(pose, "Goal", depth, recording)
        assert hint.visible and hint.crop.shape == (64, 64, 3)
    width = (1.2 * (setup.find(far, "Goal").box[2] - setup.find(far, "Goal").box[0])) * 1280 / 128
    assert recording.sizes[0][0] == round(width) < 64  # far: the sensor's own pixels, upsampled afterwards
    assert recording.sizes[1] == (64, 64)  # near: more sensor pixels than the crop holds


def test_which_glyphs_are_read_follows_the_sensor_not_the_agents_image() -> None:
    scene = _lone_sign_scene()
    readable, too_small = np.array([5.5, 2.0, 0.0]), np.array([4.5, 2.0, 0.0])  # 35 and 29 sensor px tall
    for width in (128, 256):
        camera = CameraConfig(width=width, height=width)
        renderer = FastRenderer(scene, camera)
        for config, seen in ((HintConfig(), (True, False)), (HintConfig(min_sensor_pixels=24), (True, True))):
            finder = HintFinder(scene, camera, config)
            for pose, expected in zip((readable, too_small), seen, strict=True):
                _, depth = renderer.render(pose)
                assert finder.find(pose, "Goal", depth, renderer).visible is expected, (width, config, pose)


def test_an_observation_crop_is_the_box_region_of_the_agents_image() -> None:
    setup = Setup(_lone_sign_scene(), HintConfig(crop_from="observation"))
    pose = np.array([7.0, 2.0, 0.1])
    rgb, depth = setup.renderer.render(pose)
    hint = setup.finder.find(pose, "Goal", depth, setup.renderer, rgb=rgb)
    assert hint.visible
    x0, y0, x1, y1 = hint.box
    margin = 0.1 * (x1 - x0), 0.1 * (y1 - y0)
    window = (x0 - margin[0], y0 - margin[1], x1 + margin[0], y1 + margin[1])
    expected = Image.fromarray(rgb).resize((64, 64), Image.Resampling.BILINEAR, box=window)
    assert np.array_equal(hint.crop, np.asarray(expected))
    with pytest.raises(ValueError, match="rgb"):
        setup.finder.find(pose, "Goal", depth, setup.renderer)


def _arrival_scene() -> Scene:
    """The lone sign's hall with an arrival mark for 'Goal' on the east wall instead."""
    scene = _lone_sign_scene()
    mark = SignFace(
        0, None, None, "wall", (11.9, 2.0, 1.6), math.pi, 0.3, 0.3, (SignRow("arrival", ("Goal",)),)
    )
    return Scene(scene.plan, sign_faces=(mark,))


def test_without_the_arrival_hint_the_arrival_mark_is_never_the_hint() -> None:
    pose = np.array([9.0, 2.0, 0.0])
    assert Setup(_arrival_scene()).find(pose, "Goal").visible
    _assert_no_hint(Setup(_arrival_scene(), HintConfig(arrival_hint=False)).find(pose, "Goal"))


@pytest.mark.parametrize(
    "field,value",
    [("sensor_width_px", 4), ("sensor_width_px", 1280.0), ("crop_from", "camera"), ("min_sensor_pixels", -1)],
)
def test_a_bad_sensor_config_names_its_field(field: str, value) -> None:
    with pytest.raises(ValueError, match=field):
        HintConfig(**{field: value})
