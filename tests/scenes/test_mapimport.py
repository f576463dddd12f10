"""Importing ROS map_server occupancy maps as floor plans, on maps drawn here and on the Willow Garage map."""

from __future__ import annotations

import itertools
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image
from shapely.geometry import Point, box

from signnav.errors import SignnavError
from signnav.scenes.mapimport import (
    MapImportConfig,
    import_map,
    load_occupancy_map,
    load_places_file,
    occupancy_to_floor_plan,
)
from signnav.scenes.occupancy import OccupancyMap

RES = 0.1
FREE_PX, OCCUPIED_PX, UNKNOWN_PX = 254, 0, 205  # what map_saver writes
WILLOW = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real-maps" / "willow-garage"

# The synthetic building, in metres of the map frame (origin 0, 0): (x0, y0, x1, y1) of free rectangles.
ROOM_A = (2.0, 2.0, 8.0, 7.0)
ROOM_B = (2.0, 22.0, 7.0, 28.0)
SPINE = (8.2, 2.0, 10.2, 28.0)  # a corridor with dead ends at both ends
DOOR_A = (8.0, 4.0, 8.2, 4.7)  # 0.7 m wide: the narrowest door there is
DOOR_B = (7.0, 24.0, 8.2, 24.9)
SIDE = (10.2, 14.0, 20.2, 16.0)
HALL = (20.2, 5.0, 38.0, 27.0)
PILLAR = (25.0, 10.0, 26.0, 11.0)  # 1 m2 inside the hall: clutter
BLOCK = (30.0, 18.0, 33.0, 21.0)  # 9 m2 inside the hall: a wall
ISLAND = (40.0, 20.0, 43.0, 27.0)  # free, walled, not connected
FREE_RECTS = (ROOM_A, ROOM_B, SPINE, DOOR_A, DOOR_B, SIDE, HALL)
EXPECTED_AREA = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in FREE_RECTS) - 1.0 - 9.0


def _fill(image: np.ndarray, rect: tuple[float, float, float, float], value: int) -> None:
    """Paint a world rectangle (map frame, origin 0) into an image whose row 0 is the north edge."""
    x0, y0, x1, y1 = rect
    height = image.shape[0]
    rows = slice(height - round(y1 / RES), height - round(y0 / RES))
    image[rows, round(x0 / RES) : round(x1 / RES)] = value


def _draw_building() -> np.ndarray:
    image = np.full((300, 440), UNKNOWN_PX, dtype=np.uint8)
    _fill(image, (1.0, 1.0, 39.0, 29.0), OCCUPIED_PX)
    _fill(image, (39.5, 19.5, 43.5, 27.5), OCCUPIED_PX)
    for rect in (*FREE_RECTS, ISLAND):
        _fill(image, rect, FREE_PX)
    _fill(image, PILLAR, OCCUPIED_PX)
    _fill(image, BLOCK, OCCUPIED_PX)
    for x, y in itertools.product((22.0, 27.0, 34.0), (7.0, 14.0, 24.0)):  # specks of 1 and 4 pixels
        _fill(image, (x, y, x + 0.1, y + 0.1), OCCUPIED_PX)
        _fill(image, (x + 1.0, y, x + 1.2, y + 0.2), OCCUPIED_PX)
    _fill(image, (4.0, 4.0, 4.1, 4.1), OCCUPIED_PX)
    for k in range(6):  # 1-pixel laser streaks from the hall through the east wall into the unknown
        start, end = np.array([36.0, 6.0 + 2.0 * k]), np.array([43.9, 1.0 + 3.0 * k])
        for t in np.linspace(0.0, 1.0, 200):
            x, y = start + t * (end - start)
            _fill(image, (x, y, x + 0.1, y + 0.1), FREE_PX)
    _fill(image, (38.0, 17.0, 43.9, 17.2), FREE_PX)  # a 2-pixel one
    return image


def _write_map(folder: Path, image: np.ndarray, name: str = "building", **keys: object) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(folder / f"{name}.pgm")
    doc = {
        "image": f"{name}.pgm",
        "resolution": RES,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    doc.update(keys)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def building_yaml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_map(tmp_path_factory.mktemp("map"), _draw_building())


@pytest.fixture(scope="module")
def building(building_yaml: Path):
    return import_map(building_yaml, MapImportConfig())


def test_free_space_is_one_clean_part_of_the_right_area(building) -> None:
    assert building.kind == "imported" and building.name == "building"
    assert len(building.free_space.geoms) == 1 and building.free_space.is_valid
    assert building.floor_area_m2 == pytest.approx(EXPECTED_AREA, rel=0.03)
    assert building.free_space.bounds == pytest.approx(
        (2.0, 2.0, 38.0, 28.0), abs=0.06
    )  # no streak, no island
    assert not building.free_space.intersects(box(*ISLAND))
    assert building.free_space.contains(Point(9.2, 27.5)) and building.free_space.contains(Point(8.1, 4.35))


def test_specks_are_filled_the_pillar_is_clutter_and_the_block_a_wall(building) -> None:
    (polygon,) = building.free_space.geoms
    assert len(polygon.interiors) == 1
    assert polygon.interiors[0].envelope.bounds == pytest.approx(BLOCK, abs=0.06)
    (pillar,) = building.obstacles
    assert pillar.kind == "clutter" and pillar.height == 1.0
    assert pillar.polygon.bounds == pytest.approx(PILLAR, abs=0.06)
    assert building.walkable().contains(Point(22.05, 7.05)) and building.walkable().contains(
        Point(4.05, 4.05)
    )


def test_metadata_counts_the_cleaning(building) -> None:
    meta = building.metadata
    assert meta["source"] == "building.yaml" and meta["resolution"] == RES
    assert meta["free_pixels_before"] > meta["free_pixels_after"] > 0
    assert json.loads(json.dumps(building.to_dict()))["metadata"] == meta


def test_automatic_places_are_spread_in_clear_free_space(building) -> None:
    places = building.places
    assert len(places) >= 5
    assert {p.category for p in places} == {"room", "hall", "dead_end"}
    walkable = building.walkable()
    for p in places:
        assert walkable.contains(Point(p.position))
        assert walkable.boundary.distance(Point(p.position)) >= 0.6 - 1e-6
    for a, b in itertools.combinations(places, 2):
        assert math.dist(a.position, b.position) >= 3.0
    rooms = sorted((p for p in places if p.category == "room"), key=lambda p: p.name)
    assert [p.name for p in rooms] == ["Room 1", "Room 2"]
    assert box(*ROOM_B).contains(Point(rooms[0].position)) and box(*ROOM_A).contains(Point(rooms[1].position))
    ends = [p.position for p in places if p.category == "dead_end"]
    assert len(ends) == 2 and all(box(*SPINE).contains(Point(e)) for e in ends)


def test_regions_segment_rooms_hall_and_corridor(building) -> None:
    kinds = {r.kind for r in building.regions}
    assert {"room", "hall", "corridor"} <= kinds
    by_name = {r.name: r for r in building.regions}
    for p in building.places:
        assert p.region in by_name and by_name[p.region].polygon.buffer(0.01).contains(Point(p.position))
    assert by_name["Room 1"].polygon.area == pytest.approx(30.0, rel=0.1)


def test_import_is_deterministic(building_yaml: Path, building) -> None:
    assert import_map(building_yaml, MapImportConfig()).to_dict() == building.to_dict()


def _tiny_map(tmp_path: Path, **keys: object) -> Path:
    """A 6 x 5 m map: one 3 x 2 m free room whose lower-left corner is 1 m east, 2 m north of the map's."""
    image = np.full((50, 60), OCCUPIED_PX, dtype=np.uint8)
    image[10:30, 10:40] = FREE_PX  # rows 10..29 from the top: y from 2.0 to 4.0 m
    return _write_map(tmp_path, image, "tiny", **keys)


def test_origin_and_row_order_place_a_block_where_the_map_says(tmp_path: Path) -> None:
    plan = import_map(_tiny_map(tmp_path, origin=[-5.0, 10.0, 0.0]), MapImportConfig())
    # Within simplify_m (0.05 m): the simplification may cut a corner's half-pixel chamfer along a whole side.
    assert plan.free_space.bounds == pytest.approx((-4.0, 12.0, -1.0, 14.0), abs=0.051)
    assert plan.walkable().contains(box(-3.95, 12.05, -1.05, 13.95).buffer(-0.01))
    assert plan.floor_area_m2 == pytest.approx(6.0, rel=0.05)


def test_origin_yaw_turns_the_map_about_its_corner(tmp_path: Path) -> None:
    plan = import_map(_tiny_map(tmp_path, origin=[1.0, 1.0, math.pi / 2]), MapImportConfig())
    # Local (x, y) goes to (1 - y, 1 + x): the room x 1..4, y 2..4 ends at x -3..-1, y 2..5.
    assert plan.free_space.bounds == pytest.approx((-3.0, 2.0, -1.0, 5.0), abs=0.051)


def test_negate_inverts_the_image(tmp_path: Path, building) -> None:
    path = _write_map(tmp_path, 255 - _draw_building(), negate=1)
    assert import_map(path, MapImportConfig()).free_space.equals_exact(building.free_space, 1e-9)


def test_trinary_and_scale_follow_map_server(tmp_path: Path) -> None:
    values = np.array([[0, 80, 150, 200, 205, 206, 254, 255]], dtype=np.uint8)
    Image.fromarray(values).save(tmp_path / "strip.png")
    keys = {"image": "strip.png", "resolution": 0.05, "origin": [0, 0, 0], "negate": 0}
    (tmp_path / "t.yaml").write_text(yaml.safe_dump({**keys, "occupied_thresh": 0.65, "free_thresh": 0.196}))
    occ = load_occupancy_map(tmp_path / "t.yaml").occupancy
    assert occ.tolist() == [[100, 100, -1, -1, -1, 0, 0, 0]]  # 205 unknown, 206 free: p = 49/255 < 0.196
    (tmp_path / "f.yaml").write_text(yaml.safe_dump({**keys, "occupied_thresh": 0.9, "free_thresh": 0.25}))
    assert load_occupancy_map(tmp_path / "f.yaml").occupancy.tolist() == [[100, -1, -1, 0, 0, 0, 0, 0]]
    (tmp_path / "n.yaml").write_text(
        yaml.safe_dump({**keys, "negate": 1, "occupied_thresh": 0.65, "free_thresh": 0.196})
    )
    assert load_occupancy_map(tmp_path / "n.yaml").occupancy.tolist() == [
        [0, -1, -1, 100, 100, 100, 100, 100]
    ]
    (tmp_path / "s.yaml").write_text(
        yaml.safe_dump({**keys, "mode": "scale", "occupied_thresh": 0.65, "free_thresh": 0.196})
    )
    scale = load_occupancy_map(tmp_path / "s.yaml").occupancy.tolist()[0]
    assert scale[:2] == [100, 100] and scale[5:] == [0, 0, 0] and 0 < scale[3] < scale[2] < 100


def test_colour_png_channels_are_averaged(tmp_path: Path) -> None:
    rgba = np.zeros((1, 3, 4), dtype=np.uint8)
    rgba[0, 0] = (255, 255, 255, 0)  # white, transparent: free in trinary mode (alpha is ignored)
    rgba[0, 1] = (255, 0, 0, 255)  # average 85: occupied
    rgba[0, 2] = (200, 210, 220, 255)  # average 210: free
    Image.fromarray(rgba, "RGBA").save(tmp_path / "c.png")
    doc = {"image": "c.png", "resolution": 0.1, "origin": [0, 0, 0], "negate": 0}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({**doc, "occupied_thresh": 0.65, "free_thresh": 0.196}))
    assert load_occupancy_map(tmp_path / "c.yaml").occupancy.tolist() == [[0, 100, 0]]


def _places_file(tmp_path: Path, entries: list[dict], suffix: str = ".yaml") -> Path:
    path = tmp_path / f"places{suffix}"
    path.write_text(
        json.dumps({"places": entries}) if suffix == ".json" else yaml.safe_dump({"places": entries})
    )
    return path


def test_places_file_is_honoured_and_goals_near_walls_move_clear(tmp_path: Path, building_yaml: Path) -> None:
    entries = [{"name": "Kitchen", "x": 5.0, "y": 4.5}, {"name": "Lab", "x": 37.8, "y": 20.0}]
    plan = import_map(building_yaml, MapImportConfig(), _places_file(tmp_path, entries, ".json"))
    kitchen, lab = plan.place("Kitchen"), plan.place("Lab")
    assert kitchen.position == (5.0, 4.5) and kitchen.category == "named"
    assert lab.position[0] == pytest.approx(37.4, abs=0.15) and lab.position[1] == pytest.approx(
        20.0, abs=0.15
    )
    assert plan.walkable().boundary.distance(Point(lab.position)) >= 0.5
    assert len(plan.places) == 2 and plan.metadata["places_from"] == "given"


def test_places_list_in_memory(building_yaml: Path) -> None:
    occ = load_occupancy_map(building_yaml)
    plan = occupancy_to_floor_plan(occ, MapImportConfig(name="mine"), [("Desk", 4.5, 25.0)])
    assert plan.name == "mine" and [p.name for p in plan.places] == ["Desk"]
    assert plan.places[0].region is not None
    with pytest.raises(SignnavError, match="Twin"):
        occupancy_to_floor_plan(occ, MapImportConfig(), [("Twin", 4.5, 25.0), ("Twin", 5.0, 4.5)])


def test_a_place_outside_the_free_space_is_named(tmp_path: Path, building_yaml: Path) -> None:
    path = _places_file(tmp_path, [{"name": "Roof", "x": 41.0, "y": 22.0}])
    with pytest.raises(SignnavError, match="Roof.*not in the map's free space"):
        import_map(building_yaml, MapImportConfig(), path)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("places: [{name: A, x: 1}]", "must have name, x and y"),
        ("places: [{name: A, x: one, y: 2}]", "numeric x and y"),
        ("places: {name: A}", "expected a list under 'places'"),
        ("places: [{name: A, x: 1, y: 2}, {name: A, x: 3, y: 4}]", "appears twice"),
        ("places: [a, b", "not valid YAML"),
    ],
)
def test_malformed_places_file(tmp_path: Path, text: str, problem: str) -> None:
    path = tmp_path / "bad-places.yaml"
    path.write_text(text)
    with pytest.raises(SignnavError, match=problem) as error:
        load_places_file(path)
    assert "bad-places.yaml" in str(error.value) and "\n" not in str(error.value)


def _yaml_with(tmp_path: Path, **changes: object) -> Path:
    path = _tiny_map(tmp_path)
    doc = yaml.safe_load(path.read_text())
    doc.update(changes)
    for key in [k for k, v in changes.items() if v is None]:
        del doc[key]
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(
    ("changes", "problem"),
    [
        ({"resolution": 0}, "resolution must be positive"),
        ({"resolution": "fine"}, "resolution must be a number"),
        ({"resolution": 5}, r"resolution must be between 0.005 and 1 m per pixel .*, got 5$"),
        ({"resolution": 1000}, "resolution must be between 0.005 and 1 m per pixel"),
        ({"resolution": 0.001}, "resolution must be between 0.005 and 1 m per pixel"),
        ({"resolution": float("inf")}, "resolution must be a number, got inf"),
        ({"origin": [1.0e300, 1.0e300, 0]}, r"origin x and y must be within 100000 m of 0 .*1e\+300"),
        ({"origin": [0.0, -2.0e5, 0.0]}, "origin x and y must be within 100000 m of 0"),
        (
            {"origin": [0.0, 0.0, 90.0]},
            r"origin yaw is in radians and must be within \[-2 pi, 2 pi\], got 90",
        ),
        ({"origin": [float("nan"), 0.0, 0.0]}, r"origin must be three numbers \[x, y, yaw\]"),
        ({"origin": "0 0 0"}, r"origin must be three numbers \[x, y, yaw\]"),
        ({"free_thresh": -0.1}, r"free_thresh must be in \[0, 1\]"),
        ({"occupied_thresh": float("nan")}, "occupied_thresh must be a number, got nan"),
        ({"negate": 0.5}, "negate must be 0 or 1"),
        ({"mode": ["trinary"]}, "mode must be one of trinary, scale"),
        ({"free_thresh": None, "origin": None}, "missing key.*origin, free_thresh"),
        ({"occupied_thresh": 1.5}, r"occupied_thresh must be in \[0, 1\]"),
        ({"free_thresh": 0.7}, "free_thresh .* must be below occupied_thresh"),
        ({"negate": 2}, "negate must be 0 or 1"),
        ({"origin": [0, 0]}, r"origin must be three numbers \[x, y, yaw\]"),
        ({"mode": "raw"}, "mode 'raw' is not supported"),
        ({"mode": "fancy"}, "mode must be one of"),
        ({"image": "nowhere.pgm"}, "tiny.yaml: map image .*nowhere.pgm not found"),
    ],
)
def test_bad_yaml_is_named(tmp_path: Path, changes: dict, problem: str) -> None:
    with pytest.raises(SignnavError, match=problem) as error:
        load_occupancy_map(_yaml_with(tmp_path, **changes))
    assert "tiny" in str(error.value) and "\n" not in str(error.value)


def test_numbers_yaml_1_1_reads_as_text_are_read_as_map_server_reads_them(tmp_path: Path) -> None:
    path = _tiny_map(tmp_path)
    path.write_text(path.read_text().replace("resolution: 0.1", "resolution: 1e-1"))
    path.write_text(path.read_text().replace("- 0.0\n", "- 2.5e+1\n", 1))
    occ = load_occupancy_map(path)
    assert occ.resolution == 0.1 and occ.origin == (25.0, 0.0, 0.0)


def test_an_image_over_the_pixel_bound_is_refused_from_its_header(tmp_path: Path) -> None:
    path = _tiny_map(tmp_path)  # 60 x 50 pixels
    assert load_occupancy_map(path, max_pixels=3000).occupancy.shape == (50, 60)
    with pytest.raises(SignnavError, match=r"tiny.pgm is 60 x 50 pixels \(0.003 Mpx\), more than the 2999 "):
        load_occupancy_map(path, max_pixels=2999)
    with pytest.raises(SignnavError, match="raise it with --max-map-pixels"):
        import_map(path, MapImportConfig(max_map_pixels=100))


def test_pillows_own_bomb_guard_neither_warns_nor_refuses_and_is_restored(
    tmp_path: Path, monkeypatch
) -> None:
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 1000)  # 3000 pixels: Pillow would refuse the tiny map
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_occupancy_map(_tiny_map(tmp_path)).occupancy.shape == (50, 60)
    assert Image.MAX_IMAGE_PIXELS == 1000


def test_an_image_format_that_runs_a_program_is_refused(tmp_path: Path) -> None:
    path = _tiny_map(tmp_path)
    Image.fromarray(np.full((50, 60), FREE_PX, dtype=np.uint8)).save(tmp_path / "tiny.eps")
    path.write_text(path.read_text().replace("tiny.pgm", "tiny.eps"))
    with pytest.raises(SignnavError, match="tiny.eps: not an image in a format map_server reads"):
        load_occupancy_map(path)


def test_unparsable_or_missing_yaml(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("image: [unclosed\nresolution: 0.1\n")
    with pytest.raises(SignnavError, match="broken.yaml: not valid YAML"):
        load_occupancy_map(path)
    with pytest.raises(SignnavError, match="absent.yaml: file not found"):
        load_occupancy_map(tmp_path / "absent.yaml")


def test_corrupt_image(tmp_path: Path) -> None:
    path = _tiny_map(tmp_path)
    (tmp_path / "tiny.pgm").write_bytes(b"P5\n60 50\n255\n" + b"\x00" * 10)
    with pytest.raises(SignnavError, match="tiny.yaml: cannot read the map image .*tiny.pgm"):
        load_occupancy_map(path)
    (tmp_path / "tiny.pgm").write_bytes(b"not an image at all")
    with pytest.raises(SignnavError, match="tiny.yaml: cannot read the map image .*tiny.pgm"):
        load_occupancy_map(path)


def test_no_free_space(tmp_path: Path) -> None:
    unknown = _write_map(tmp_path, np.full((40, 40), UNKNOWN_PX, dtype=np.uint8), "unknown")
    with pytest.raises(SignnavError, match="unknown.yaml: the map has no free pixels"):
        import_map(unknown, MapImportConfig())
    streaks = np.full((40, 40), UNKNOWN_PX, dtype=np.uint8)
    streaks[5:35, 10] = streaks[20, 5:35] = FREE_PX
    with pytest.raises(SignnavError, match="no free space is left after cleaning"):
        import_map(_write_map(tmp_path, streaks, "streaks"), MapImportConfig())


@pytest.mark.parametrize(
    "field",
    [
        "agent_radius",
        "min_passage_m",
        "wall_height",
        "simplify_m",
        "place_spacing_m",
        "max_map_pixels",
        "max_map_area_m2",
    ],
)
def test_config_names_a_bad_field(field: str) -> None:
    with pytest.raises(ValueError, match=f"MapImportConfig.{field}"):
        MapImportConfig(**{field: -1.0})


def test_free_space_along_the_border_warns(tmp_path: Path) -> None:
    image = np.full((60, 60), FREE_PX, dtype=np.uint8)
    with pytest.warns(UserWarning, match="image border"):
        import_map(_write_map(tmp_path, image, "open"), MapImportConfig())


def test_occupancy_map_pixel_world_round_trip() -> None:
    occ = OccupancyMap(np.zeros((7, 9), np.int8), 0.25, (3.0, -2.0, 0.4))
    xy = occ.pixel_to_world([2.0], [5.0])[0]
    assert occ.world_to_pixel(*xy) == pytest.approx((2.0, 5.0))


def test_a_window_keeps_every_pixel_where_the_whole_map_has_it() -> None:
    occ = OccupancyMap(np.arange(63, dtype=np.int8).reshape(7, 9), 0.25, (3.0, -2.0, 0.4))
    window = occ.window(slice(2, 6), slice(3, 8))
    assert window.offset == (2, 3) and window.image_shape == (7, 9)
    assert window.occupancy[0, 0] == occ.occupancy[2, 3]
    assert window.pixel_to_world([1.0], [2.0]).tolist() == occ.pixel_to_world([3.0], [5.0]).tolist()
    assert window.world_to_pixel(*occ.pixel_to_world([3.0], [5.0])[0]) == pytest.approx((1.0, 2.0))
    assert window.window(slice(1, 2), slice(0, 1)).offset == (3, 3)
    with pytest.raises(ValueError, match="not inside the image"):
        OccupancyMap(np.zeros((7, 9), np.int8), 0.25, (0.0, 0.0, 0.0), offset=(1, 0))


def test_unknown_round_the_building_costs_nothing_and_changes_nothing(tmp_path: Path, building) -> None:
    pad = 1500  # 3300 x 3440 pixels, 11 Mpx, of unknown round the building's 300 x 440
    image = np.pad(_draw_building(), pad, constant_values=UNKNOWN_PX)
    path = _write_map(tmp_path, image, origin=[-pad * RES, -pad * RES, 0.0])
    started = time.perf_counter()
    padded = import_map(path, MapImportConfig())
    assert time.perf_counter() - started < 5.0  # 0.3 s here; the whole image takes 18 s
    assert padded.metadata["image_shape"] == [3300, 3440]
    assert padded.metadata["free_pixels_before"] == building.metadata["free_pixels_before"]
    assert padded.free_space.equals_exact(building.free_space, 1e-9)
    for ours, theirs in zip(padded.obstacles, building.obstacles, strict=True):
        assert ours.polygon.equals_exact(theirs.polygon, 1e-9)
    for ours, theirs in zip(padded.regions, building.regions, strict=True):
        assert (ours.name, ours.kind) == (theirs.name, theirs.kind)
        assert ours.polygon.symmetric_difference(theirs.polygon).area < 1e-9
    # A room's centre may move along the ridge of equal clearance: scipy's maximum_position breaks ties by an
    # unstable sort, which an image of another size orders otherwise.
    walls = building.walkable().boundary
    for ours, theirs in zip(padded.places, building.places, strict=True):
        assert (ours.name, ours.category, ours.region) == (theirs.name, theirs.category, theirs.region)
        assert math.dist(ours.position, theirs.position) < 1.0
        assert walls.distance(Point(ours.position)) == pytest.approx(
            walls.distance(Point(theirs.position)), abs=0.1
        )


def test_free_space_over_the_area_bound_is_refused_before_cleaning(building_yaml: Path) -> None:
    # The free pixels span x 2..43.9 m (the streaks and the island count: it is before cleaning), y 1..28 m.
    with pytest.raises(
        SignnavError,
        match=r"building.yaml: the map's free space spans 42 x 27 m \(1,13\d m2\), more "
        r"than the 1,000 m2 allowed; check its resolution \(0.1 m per pixel\) or raise the bound with "
        "--max-map-area-m2",
    ):
        import_map(building_yaml, MapImportConfig(max_map_area_m2=1000.0))
    assert import_map(building_yaml, MapImportConfig(max_map_area_m2=1200.0)).floor_area_m2 > 0


@pytest.mark.integration
@pytest.mark.skipif(not (WILLOW / "willow-full.yaml").exists(), reason="../shared Willow Garage map not here")
def test_willow_garage(tmp_path: Path) -> None:
    doc = yaml.safe_load((WILLOW / "willow-full.yaml").read_text())
    doc["image"] = str((WILLOW / doc["image"]).resolve())
    # The map's unknown grey is 206, not map_saver's 205: under free_thresh 0.196 map_server reads it as free
    # (p = 49/255 = 0.192), and the whole image becomes floor. Below 0.192 it stays unknown.
    doc["free_thresh"] = min(doc["free_thresh"], 0.19)
    path = tmp_path / "willow-full.yaml"
    path.write_text(yaml.safe_dump(doc))
    started = time.perf_counter()
    plan = import_map(path, MapImportConfig())
    assert time.perf_counter() - started < 10.0
    assert 1000.0 <= plan.floor_area_m2 <= 1600.0
    assert len(plan.free_space.geoms) == 1 and plan.free_space.is_valid
    assert len(plan.places) >= 8
    walkable = plan.walkable()
    assert all(walkable.contains(Point(p.position)) for p in plan.places)
