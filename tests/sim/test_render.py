"""The renderers: what a user checks of an RGB-D frame, and that the fast and the mesh renderer agree.

Geometry is checked by hand in scenes built here (a bare corridor, a box room), where the depth of a wall,
the floor and the ceiling follow from the camera's row slopes; agreement is checked at random navigable
poses of the small building and of a scene of the tiny dataset.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from shapely.geometry import box

from signnav.datasets import read_manifest
from signnav.scenes.floorplan import FloorPlan, Obstacle, Style
from signnav.scenes.io import load_scene, save_scene
from signnav.scenes.semantics import Scene
from signnav.signage.world import load_world
from signnav.sim.camera import CameraConfig
from signnav.sim.render_fast import FastRenderer
from signnav.sim.render_mesh import MeshRenderer

RENDERERS = ("fast", "mesh")
POSES = 24
# Distinct hues, so that a surface's colour says which texture it got (white light keeps chromaticity).
STYLE = Style(
    wall_color=(0.3, 0.5, 0.8),
    accent_color=(0.3, 0.5, 0.8),
    floor_color=(0.7, 0.4, 0.2),
    ceiling_color=(0.9, 0.9, 0.9),
)
CORRIDOR = (20.0, 2.4)  # length (x) and width (y) of the bare corridor


def _make(kind: str, scene: Scene, camera: CameraConfig | None = None) -> FastRenderer | MeshRenderer:
    if kind == "fast":
        return FastRenderer(scene, camera)
    return MeshRenderer.from_scene(scene, camera)


def _corridor(obstacles: tuple[Obstacle, ...] = ()) -> Scene:
    """A bare corridor along +x, [0, 20] x [0, 2.4], 3 m high, no signs."""
    length, width = CORRIDOR
    plan = FloorPlan(
        name="corridor", kind="office", free_space=box(0, 0, length, width), obstacles=obstacles, style=STYLE
    )
    return Scene(plan)


def _random_poses(grid, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    cells = np.argwhere(grid.navigable)
    xy = grid.to_world(cells[rng.choice(len(cells), count, replace=False)])
    return np.column_stack([xy, rng.uniform(-math.pi, math.pi, count)])


def _chroma(rgb: np.ndarray) -> np.ndarray:
    mean = rgb.reshape(-1, 3).astype(np.float64).mean(axis=0)
    return mean / mean.sum()


@pytest.fixture(scope="module", params=["small_building", "tiny_dataset"])
def paired_frames(request, small_building_world) -> list[tuple[np.ndarray, ...]]:
    """(rgb fast, depth fast, rgb mesh, depth mesh) at random navigable poses of a scene."""
    if request.param == "small_building":
        scene, grid = small_building_world.scene, small_building_world.grid
    else:
        data: Path = request.getfixturevalue("tiny_dataset")
        scene_id = read_manifest(data)["scenes"][0]["id"]
        scene = load_scene(data / "scenes" / f"{scene_id}.json")
        grid = load_world(scene).grid
    fast, mesh = FastRenderer(scene), MeshRenderer.from_scene(scene)
    return [(*fast.render(pose), *mesh.render(pose)) for pose in _random_poses(grid, POSES, seed=11)]


def test_fast_and_mesh_depth_agree(paired_frames) -> None:
    for _, depth_fast, _, depth_mesh in paired_frames:
        relative = np.abs(depth_fast - depth_mesh) / np.maximum(depth_mesh, 1e-6)
        assert (relative <= 0.01).mean() >= 0.99


def test_fast_and_mesh_rgb_agree(paired_frames) -> None:
    for rgb_fast, _, rgb_mesh, _ in paired_frames:
        difference = np.abs(rgb_fast.astype(np.int16) - rgb_mesh.astype(np.int16))
        assert difference.mean() < 2.0
        assert (difference.max(axis=2) <= 8).mean() >= 0.98


@pytest.mark.parametrize("kind", RENDERERS)
@pytest.mark.parametrize("width,height", [(64, 64), (128, 128), (224, 224), (512, 320)])
def test_shapes_dtypes_and_range(kind: str, width: int, height: int, small_building_world) -> None:
    camera = CameraConfig(width=width, height=height)
    pose = (8.0, 1.2, 0.3)
    rgb, depth = _make(kind, small_building_world.scene, camera).render(pose)
    assert rgb.shape == (height, width, 3) and rgb.dtype == np.uint8
    assert depth.shape == (height, width) and depth.dtype == np.float32
    assert depth.min() > 0.0 and depth.max() <= camera.max_depth
    assert rgb.std() > 10  # a picture, not a flat fill
    # Rows and columns are not mixed up in a non-square image: the other renderer sees the same.
    other = _make("mesh" if kind == "fast" else "fast", small_building_world.scene, camera).render(pose)[1]
    assert (np.abs(depth - other) <= 0.01 * other).mean() >= 0.99


@pytest.mark.parametrize("kind", RENDERERS)
def test_depth_is_clipped_at_max_depth(kind: str) -> None:
    camera = CameraConfig(max_depth=2.0)
    _, depth = _make(kind, _corridor(), camera).render((1.0, 1.2, 0.0))  # looking down 19 m of corridor
    assert depth.max() == pytest.approx(2.0)
    assert (depth == np.float32(2.0)).mean() > 0.1
    assert depth.min() > 0.0


@pytest.mark.parametrize("kind", RENDERERS)
def test_floor_ceiling_and_walls_get_their_colours(kind: str) -> None:
    rgb, depth = _make(kind, _corridor()).render((2.0, 1.2, 0.0))  # in the middle, looking along the corridor
    floor, ceiling = rgb[-10:, 40:88], rgb[:10, 40:88]
    left_wall, right_wall = rgb[60:68, :12], rgb[60:68, -12:]
    targets = {
        "floor": np.array(STYLE.floor_color) / sum(STYLE.floor_color),
        "ceiling": np.array(STYLE.ceiling_color) / sum(STYLE.ceiling_color),
        "wall": np.array(STYLE.wall_color) / sum(STYLE.wall_color),
    }
    for region, expected in (
        (floor, "floor"),
        (ceiling, "ceiling"),
        (left_wall, "wall"),
        (right_wall, "wall"),
    ):
        chroma = _chroma(region)
        nearest = min(targets, key=lambda name: float(np.linalg.norm(chroma - targets[name])))
        assert nearest == expected, (expected, chroma)
    # The corridor's two side walls face north and south: the fixed light makes one brighter.
    assert abs(float(left_wall.mean()) - float(right_wall.mean())) > 20


@pytest.mark.parametrize("kind", RENDERERS)
def test_a_corner_shows_two_brightnesses(kind: str) -> None:
    length, width = CORRIDOR
    # 1.2 m from the east end wall and from the north wall, looking north-east into the corner between them.
    rgb, depth = _make(kind, _corridor()).render((length - width / 2, width / 2, math.pi / 4))
    north_wall, east_wall = rgb[58:70, 4:28].mean(), rgb[58:70, 100:124].mean()
    assert depth[64, 4:28].mean() == pytest.approx(
        depth[64, 100:124].mean(), rel=0.02
    )  # as far as each other
    assert abs(float(north_wall) - float(east_wall)) > 0.08 * max(north_wall, east_wall)


@pytest.mark.parametrize("kind", RENDERERS)
def test_depth_of_wall_floor_and_ceiling_by_hand(kind: str) -> None:
    camera = CameraConfig()
    length, width = CORRIDOR
    distance = 3.0
    _, depth = _make(kind, _corridor(), camera).render(
        (length - distance, width / 2, 0.0)
    )  # facing the end wall
    centre = camera.height // 2, camera.width // 2
    assert depth[centre] == pytest.approx(distance, abs=1e-3)
    assert depth[centre[0], 40:88] == pytest.approx(
        np.full(48, distance), abs=1e-3
    )  # a plane across the axis
    rows = camera.row_slopes()
    floor_depth = camera.height_m / -rows[-1]
    ceiling_depth = (3.0 - camera.height_m) / rows[0]
    assert floor_depth < distance and ceiling_depth < distance
    assert depth[-1, 40:88] == pytest.approx(np.full(48, floor_depth), abs=1e-3)
    assert depth[0, 40:88] == pytest.approx(np.full(48, ceiling_depth), abs=1e-3)


def test_render_batch_equals_rendering_one_by_one(small_building_world) -> None:
    renderer = FastRenderer(small_building_world.scene, CameraConfig(width=96, height=80))
    poses = _random_poses(small_building_world.grid, 7, seed=5)
    rgb, depth = renderer.render_batch(poses)
    assert rgb.shape == (7, 80, 96, 3) and depth.shape == (7, 80, 96)
    for k, pose in enumerate(poses):
        one_rgb, one_depth = renderer.render(pose)
        assert np.array_equal(rgb[k], one_rgb)
        assert np.array_equal(depth[k], one_depth)


@pytest.mark.parametrize("kind", RENDERERS)
def test_a_window_at_native_resolution_is_a_cut_of_the_frame(kind: str, small_building_world) -> None:
    renderer = _make(kind, small_building_world.scene)
    pose = (2.4, 1.2, 0.0)
    rgb, depth = renderer.render(pose)
    cut_rgb, cut_depth = renderer.render(pose, window=(32, 16, 96, 80), size=(64, 64))
    assert np.array_equal(cut_rgb, rgb[16:80, 32:96])
    assert np.array_equal(cut_depth, depth[16:80, 32:96])
    with pytest.raises(ValueError, match="x1 > x0"):
        renderer.render(pose, window=(50, 10, 40, 20))


@pytest.mark.parametrize("kind", RENDERERS)
def test_same_pose_same_bytes(kind: str, small_building_world) -> None:
    pose = (30.0, 2.0, 2.0)
    first = _make(kind, small_building_world.scene).render(pose)
    again = _make(kind, small_building_world.scene)
    for frame in (again.render(pose), again.render(pose)):
        assert first[0].tobytes() == frame[0].tobytes()
        assert first[1].tobytes() == frame[1].tobytes()


def test_mesh_renderer_on_a_box_room_made_with_trimesh() -> None:
    room = trimesh.creation.box(extents=(6.0, 4.0, 3.0))
    room.apply_translation((0.0, 0.0, 1.5))  # floor at z = 0, centre at the origin
    room.invert()  # faces turned inwards, as a room's
    room.visual.face_colors = [200, 40, 40, 255]
    camera = CameraConfig()
    renderer = MeshRenderer.from_trimesh(room, camera)
    rgb, depth = renderer.render((0.0, 0.0, 0.0))
    assert depth[64, 64] == pytest.approx(3.0, abs=1e-3)  # the east wall, 3 m away
    assert depth[-1, 64] == pytest.approx(camera.height_m / -camera.row_slopes()[-1], abs=1e-3)
    assert depth[0, 64] == pytest.approx((3.0 - camera.height_m) / camera.row_slopes()[0], abs=1e-3)
    assert renderer.render((0.0, 0.0, math.pi / 2))[1][64, 64] == pytest.approx(2.0, abs=1e-3)
    red, green, blue = (float(c) for c in rgb[48:80, 48:80].reshape(-1, 3).mean(axis=0))
    assert red > 3 * green and red > 3 * blue  # the mesh's own colour
    moved = trimesh.Scene()
    moved.add_geometry(room, transform=trimesh.transformations.translation_matrix((10.0, 5.0, 0.0)))
    assert MeshRenderer.from_trimesh(moved, camera).render((10.0, 5.0, 0.0))[1][64, 64] == pytest.approx(
        3.0, abs=1e-3
    )


def test_mesh_renderer_from_the_saved_glb_sees_the_scene(small_building_world, tmp_path: Path) -> None:
    glb, _ = save_scene(small_building_world.scene, tmp_path)
    from_glb = MeshRenderer.from_glb(glb)
    from_scene = MeshRenderer.from_scene(small_building_world.scene)
    for pose in _random_poses(small_building_world.grid, 5, seed=2):
        rgb_glb, depth_glb = from_glb.render(pose)
        rgb_scene, depth_scene = from_scene.render(pose)
        assert (np.abs(depth_glb - depth_scene) <= 1e-3).mean() >= 0.999
        # The GLB's signs are coarser than the renderer's own; everything else is the same texture.
        assert np.abs(rgb_glb.astype(np.int16) - rgb_scene.astype(np.int16)).mean() < 3.0


@pytest.mark.parametrize("kind", ["fast", "mesh"])
def test_the_top_of_a_low_obstacle_is_seen_from_above(kind: str) -> None:
    bench_height = 0.45
    bench = Obstacle("bench", box(10.0, 0.8, 12.0, 1.6), bench_height)
    camera = CameraConfig()
    # 0.6 m before the bench's west end, looking east along it: the lower rows come down on its top.
    _, depth = _make(kind, _corridor((bench,)), camera).render((9.4, 1.2, 0.0))
    rows = camera.row_slopes()
    for row in (100, 110, camera.height - 1):
        expected = (camera.height_m - bench_height) / -rows[row]
        assert depth[row, 64] == pytest.approx(expected, abs=1e-3), row
