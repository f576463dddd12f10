import json
import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
import trimesh
from shapely.geometry import box
from shapely.ops import unary_union

from signnav.errors import SignnavError
from signnav.geometry import face_right_heading, heading_vector
from signnav.scenes.floorplan import Door, FloorPlan, Obstacle, Style, wall_segments
from signnav.scenes.io import SCENE_FORMAT, SCENE_FORMAT_VERSION, load_scene, load_scene_mesh, save_scene
from signnav.scenes.mesh import DOOR_LEAF_HEIGHT_M, MESH_PARTS, build_scene_mesh
from signnav.scenes.semantics import ARROW_CLASSES, Scene, SignFace, SignRow
from signnav.scenes.textures import sign_face_size

WALL_HEIGHT = 3.0


def make_scene() -> Scene:
    """An L-shaped corridor with a pillar and a bench, a room through an open door, a closed door, two
    signs."""
    free = unary_union([box(0, 0, 10, 2), box(0, 0, 2, 8), box(2.2, 4, 6, 8), box(2.0, 5.5, 2.2, 6.5)])
    plan = FloorPlan(
        name="test-l",
        kind="office",
        free_space=free,
        obstacles=(
            Obstacle("pillar", box(4.8, 0.8, 5.2, 1.2), 3.0),
            Obstacle("bench", box(7.0, 1.5, 8.5, 1.9), 0.45),
        ),
        doors=(Door((2.1, 6.0), 1.0, 0.0, 0.2),),
        closed_doors=(Door((7.0, 0.0), 0.9, math.pi / 2, 0.2),),
        wall_height=WALL_HEIGHT,
        style=Style(floor_pattern="terrazzo"),
    )
    hanging = SignFace(
        0,
        0,
        0,
        "hanging",
        (1.0, 1.0, 2.4),
        0.0,
        *sign_face_size(2, False),
        (SignRow("right", ("Room A",)), SignRow("left", ("Exit",))),
    )
    wall = SignFace(
        1,
        None,
        None,
        "wall",
        (6.0, 1.98, 1.6),
        -math.pi / 2,
        *sign_face_size(1, False),
        (SignRow("arrival", ("Desk",)),),
    )
    return Scene(plan=plan, sign_faces=(hanging, wall))


@pytest.fixture(scope="module")
def scene() -> Scene:
    return make_scene()


@pytest.fixture(scope="module")
def mesh(scene) -> trimesh.Scene:
    return build_scene_mesh(scene)


def _quads(geometry: trimesh.Trimesh) -> np.ndarray:
    """Corners (N, 4, 3) of a part made of quads (four vertices each, in order)."""
    return geometry.vertices.reshape(-1, 4, 3)


def test_parts_are_named_with_named_materials(mesh):
    assert list(mesh.geometry) == [p for p in MESH_PARTS if p in mesh.geometry]
    assert set(mesh.geometry) == set(MESH_PARTS)
    names = {part: g.visual.material.name for part, g in mesh.geometry.items()}
    assert names["floor"] == "floor_terrazzo" and names["walls"] == "wall" and names["signs"] == "sign_atlas"


def test_every_wall_segment_has_a_quad_facing_the_free_space(scene, mesh):
    segments = wall_segments(scene.plan)
    segments = segments[np.hypot(*(segments[:, 2:] - segments[:, :2]).T) > 1e-9]
    quads = np.concatenate([_quads(mesh.geometry["walls"]), _quads(mesh.geometry["door_frames"])])
    assert len(quads) == len(segments)
    bottoms = {tuple(sorted(map(tuple, np.round(q[q[:, 2] == 0][:, :2], 6)))) for q in quads}
    for x0, y0, x1, y1 in segments:
        assert tuple(sorted([(round(x0, 6), round(y0, 6)), (round(x1, 6), round(y1, 6))])) in bottoms
    for part in ("walls", "door_frames"):
        walls = mesh.geometry[part]
        assert walls.vertices[:, 2].min() == 0.0 and walls.vertices[:, 2].max() == WALL_HEIGHT
        probe = walls.triangles_center + 0.05 * walls.face_normals
        assert np.all(np.abs(walls.face_normals[:, 2]) < 1e-9)
        assert shapely.contains_xy(scene.plan.free_space, probe[:, 0], probe[:, 1]).all()


def test_open_door_jambs_get_the_door_frame_material(mesh):
    frames = mesh.geometry["door_frames"]
    assert len(frames.faces) == 4  # the two sides of the opening
    assert np.allclose(np.sort(np.unique(np.round(frames.vertices[:, 1], 6))), [5.5, 6.5])
    assert frames.vertices[:, 0].min() == pytest.approx(2.0) and frames.vertices[:, 0].max() == pytest.approx(
        2.2
    )


def test_wall_texture_coordinates_are_world_scaled(mesh):
    walls = mesh.geometry["walls"]
    quad_uv = walls.visual.uv.reshape(-1, 4, 2)
    quads = _quads(walls)
    width = np.linalg.norm(quads[:, 1, :2] - quads[:, 0, :2], axis=1)
    tile_w, tile_h = 2.0, 8.0
    assert np.allclose(quad_uv[:, 1, 0] - quad_uv[:, 0, 0], width / tile_w)
    assert np.allclose(quad_uv[:, :, 1], quads[:, :, 2] / tile_h)


def test_floor_covers_the_free_space_and_the_ceiling_is_at_wall_height(scene, mesh):
    floor, ceiling = mesh.geometry["floor"], mesh.geometry["ceiling"]
    assert floor.area == pytest.approx(scene.plan.free_space.area, rel=1e-9)
    assert ceiling.area == pytest.approx(scene.plan.free_space.area, rel=1e-9)
    assert np.all(floor.vertices[:, 2] == 0.0) and np.allclose(floor.face_normals, [0, 0, 1])
    assert np.all(ceiling.vertices[:, 2] == WALL_HEIGHT) and np.allclose(ceiling.face_normals, [0, 0, -1])
    assert np.allclose(floor.visual.uv, floor.vertices[:, :2] / 1.0)  # terrazzo spans 1 m


def test_obstacles_are_extruded_with_outward_sides_and_a_cap_below_the_ceiling(scene, mesh):
    obstacles = mesh.geometry["obstacles"]
    sides = np.abs(obstacles.face_normals[:, 2]) < 1e-9
    assert sides.sum() == 16 and (~sides).sum() == 2  # pillar and bench sides, the bench top
    assert np.allclose(obstacles.triangles_center[~sides, 2], 0.45) and np.allclose(
        obstacles.face_normals[~sides], [0, 0, 1]
    )
    footprints = shapely.union_all([o.polygon for o in scene.plan.obstacles])
    probe = obstacles.triangles_center[sides] + 0.05 * obstacles.face_normals[sides]
    assert not shapely.contains_xy(footprints, probe[:, 0], probe[:, 1]).any()
    assert obstacles.vertices[:, 2].max() == pytest.approx(WALL_HEIGHT)


def test_closed_door_leaf_stands_one_cm_in_front_of_the_wall(mesh):
    doors = mesh.geometry["doors"]
    assert len(doors.faces) == 2  # an outer wall: free space on one side only
    assert np.allclose(doors.vertices[:, 1], 0.01)
    assert doors.vertices[:, 0].min() == pytest.approx(6.55) and doors.vertices[:, 0].max() == pytest.approx(
        7.45
    )
    assert doors.vertices[:, 2].max() == pytest.approx(DOOR_LEAF_HEIGHT_M)
    assert np.allclose(doors.face_normals, [0, 1, 0])


def test_sign_quads_face_their_readers_and_their_texture_reads_left_to_right(scene, mesh):
    signs = mesh.geometry["signs"]
    quads, quad_uv = _quads(signs), signs.visual.uv.reshape(-1, 4, 2)
    normals = signs.face_normals.reshape(-1, 2, 3)
    for face, corners, uv, normal in zip(scene.sign_faces, quads, quad_uv, normals, strict=True):
        assert np.allclose(normal, np.append(heading_vector(face.normal_heading), 0.0))
        right = heading_vector(face_right_heading(face.normal_heading))
        left_edge = corners[uv[:, 0] == uv[:, 0].min()]
        assert len(left_edge) == 2
        assert np.allclose(left_edge[:, :2], np.asarray(face.center[:2]) - face.width / 2 * right)
        # trimesh's uv has v up (the image's top row at the largest v): the top edge is at the face's top
        top_edge = corners[uv[:, 1] == uv[:, 1].max()]
        assert np.allclose(top_edge[:, 2], face.center[2] + face.height / 2)


def _atlas_whiteness(signs: trimesh.Trimesh, quad: int, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Whiteness of the sign texture at fractions s (left to right as seen by a reader) and t (bottom to
    top)."""
    atlas = np.asarray(signs.visual.material.baseColorTexture.convert("RGB"), dtype=np.float64).mean(axis=2)
    uv = signs.visual.uv.reshape(-1, 4, 2)[quad]
    u = uv[0, 0] + s * (uv[1, 0] - uv[0, 0])
    v = uv[0, 1] + t * (uv[3, 1] - uv[0, 1])
    rows = np.clip(((1.0 - v) * atlas.shape[0]).astype(int), 0, atlas.shape[0] - 1)
    cols = np.clip((u * atlas.shape[1]).astype(int), 0, atlas.shape[1] - 1)
    return atlas[rows, cols]


def test_sign_arrows_point_the_right_way_in_the_world(scene, mesh):
    signs = mesh.geometry["signs"]
    corners = _quads(signs)[0]  # face 0: "right" on the top row, "left" on the bottom row
    right = np.append(heading_vector(face_right_heading(scene.sign_faces[0].normal_heading)), 0.0)
    assert (corners[1] - corners[0]) @ right > 0  # corner 0 is the reader's left, corner 1 the right
    s, t = np.meshgrid(np.linspace(0.02, 0.98, 60), np.linspace(0.02, 0.98, 60))
    white = _atlas_whiteness(signs, 0, s, t) - 100
    white = np.clip(white, 0, None)
    top, bottom = t > 0.5, t < 0.5
    assert white[top & (s > 0.5)].sum() > 1.2 * white[top & (s < 0.5)].sum()  # right arrow on the top row
    assert white[bottom & (s < 0.5)].sum() > 1.2 * white[bottom & (s > 0.5)].sum()  # left arrow below


def test_hanging_faces_get_a_back_panel_unless_another_face_backs_them(scene, mesh):
    backs = mesh.geometry["sign_backs"]
    face = scene.sign_faces[0]
    assert len(backs.faces) == 2  # the hanging face only
    assert np.allclose(backs.face_normals, -np.append(heading_vector(face.normal_heading), 0.0))
    assert np.allclose(backs.vertices[:, 0], face.center[0] - 0.01)
    twin = replace(face, index=2, normal_heading=math.pi)
    paired = build_scene_mesh(replace(scene, sign_faces=(face, twin)))
    assert "sign_backs" not in paired.geometry and len(paired.geometry["signs"].faces) == 4


def test_same_scene_same_mesh(scene, mesh):
    again = build_scene_mesh(make_scene())
    for part, geometry in mesh.geometry.items():
        assert np.array_equal(geometry.vertices, again.geometry[part].vertices)
        assert np.array_equal(geometry.visual.uv, again.geometry[part].visual.uv)


def as_json(scene: Scene) -> dict:
    """scene.to_dict() as JSON reads it back, with each geometry in a canonical form."""

    def canonical(value):
        if isinstance(value, dict) and "coordinates" in value:
            # FloorPlan.to_dict may start a ring at another vertex after a round trip; the shape is the same
            return shapely.normalize(shapely.geometry.shape(value)).wkt
        if isinstance(value, dict):
            return {k: canonical(v) for k, v in value.items()}
        if isinstance(value, list):
            return [canonical(v) for v in value]
        return value

    return canonical(json.loads(json.dumps(scene.to_dict())))


def test_save_load_round_trip(scene, mesh, tmp_path):
    glb, json_path = save_scene(scene, tmp_path / "out")
    assert (glb.name, json_path.name) == ("test-l.glb", "test-l.json")
    assert as_json(load_scene(json_path)) == as_json(scene)
    assert as_json(load_scene(glb)) == as_json(scene)
    document = json.loads(json_path.read_text())
    assert (document["format"], document["version"]) == (SCENE_FORMAT, SCENE_FORMAT_VERSION)
    loaded = load_scene_mesh(glb)
    assert np.allclose(loaded.bounds, mesh.bounds, atol=1e-5)
    assert len(loaded.faces) == sum(len(g.faces) for g in mesh.geometry.values())
    walls = loaded.metadata["parts"]["walls"]
    assert np.allclose(
        loaded.vertices[loaded.faces[walls[0] : walls[1]]], mesh.geometry["walls"].triangles, atol=1e-5
    )
    assert np.allclose(load_scene_mesh(json_path).bounds, mesh.bounds, atol=1e-5)
    assert sorted(p.name for p in glb.parent.iterdir()) == ["test-l.glb", "test-l.json"]  # no temporary files


def test_glb_is_y_up_for_viewers(scene, tmp_path):
    glb, _ = save_scene(scene, tmp_path)
    raw = trimesh.load_scene(glb)
    assert np.allclose(raw.bounds, [[0, 0, -8], [10, WALL_HEIGHT, 0]], atol=1e-5)  # (x, z, -y)


def test_two_saves_give_identical_bytes(scene, tmp_path):
    first = save_scene(scene, tmp_path / "a")
    second = save_scene(make_scene(), tmp_path / "b")
    for a, b in zip(first, second, strict=True):
        assert a.read_bytes() == b.read_bytes()


def _assert_one_line_error(path, match):
    with pytest.raises(SignnavError, match=match) as info:
        load_scene(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_bad_scene_files_raise_signnav_error(scene, tmp_path):
    _, json_path = save_scene(scene, tmp_path)
    document = json.loads(json_path.read_text())
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "signnav-scene", "vers')
    _assert_one_line_error(bad, "not valid JSON")
    bad.write_text(json.dumps({**document, "format": "habitat"}))
    _assert_one_line_error(bad, "not a signnav scene")
    bad.write_text(json.dumps({**document, "version": SCENE_FORMAT_VERSION + 1}))
    _assert_one_line_error(bad, "upgrade signnav")
    bad.write_text(json.dumps({**document, "plan": {"name": "x"}}))
    _assert_one_line_error(bad, "malformed")
    _assert_one_line_error(tmp_path / "missing.json", "no such")


def test_corrupt_glb_raises_signnav_error(scene, tmp_path):
    glb, _ = save_scene(scene, tmp_path)
    glb.write_bytes(glb.read_bytes()[:500])
    with pytest.raises(SignnavError, match="test-l.glb"):
        load_scene_mesh(glb)
    glb.write_bytes(b"not a glb at all")
    with pytest.raises(SignnavError, match="GLB"):
        load_scene_mesh(glb)


def test_a_building_of_1000_m2_with_100_signs_stays_small(tmp_path):
    rng = np.random.default_rng(0)
    corridors = [box(0, y, 42.5, y + 2.5) for y in (0, 12, 24)] + [
        box(x, 0, x + 2.5, 26.5) for x in range(0, 41, 10)
    ]
    rooms = [box(x, y, x + 7.1, y + 9.1) for x in (2.7, 12.7, 22.7, 32.7) for y in (2.7, 14.7)]
    passages = [box(r.bounds[0] + 3, r.bounds[1] - 0.2, r.bounds[0] + 4, r.bounds[1]) for r in rooms]
    plan = FloorPlan(
        "big", "hospital", unary_union(corridors + rooms + passages), style=Style(floor_pattern="wood")
    )
    faces = []
    for i in range(100):
        rows = tuple(SignRow(ARROW_CLASSES[(i + k) % 7], (f"Place {k}",)) for k in range(1 + i % 3))
        center = (float(rng.uniform(0, 40)), float(rng.uniform(0, 25)), 2.3)
        faces.append(
            SignFace(
                i,
                None,
                None,
                "hanging",
                center,
                float(rng.uniform(-3, 3)),
                *sign_face_size(len(rows), True),
                rows,
            )
        )
    glb, _ = save_scene(Scene(plan, sign_faces=tuple(faces)), tmp_path, labels=True)
    assert plan.floor_area_m2 > 900
    assert glb.stat().st_size < 3_000_000
