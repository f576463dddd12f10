"""The rule-based agent: it reads arrows from hint crops, places sign faces from depth, sees only the
observation, and reaches goals by following the signs of small buildings built here."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from PIL import Image
from shapely import affinity
from shapely.geometry import box

from signnav.agents import make_agent
from signnav.agents.rule import RuleAgent, RuleAgentConfig
from signnav.agents.rule.arrows import read_arrow
from signnav.agents.rule.geometry import DepthGeometry, arrival_goal
from signnav.agents.rule.memory import Sighting
from signnav.episodes.sampling import EpisodeSampler, EpisodeSamplingConfig
from signnav.errors import SignnavError
from signnav.geometry import heading_vector, wrap_angle
from signnav.scenes.floorplan import FloorPlan, Place
from signnav.scenes.semantics import ARROW_CLASSES
from signnav.scenes.textures import SIGN_COLOR_RGB, arrow_glyph
from signnav.signage.world import World, build_world
from signnav.sim.camera import CameraConfig
from signnav.sim.hints import HintConfig, HintFinder
from signnav.sim.render_fast import FastRenderer
from signnav.sim.simulator import SceneAssets, SimConfig, Simulator

CAMERA = CameraConfig()
OBSERVATION_KEYS = {"rgb", "depth", "hint", "hint_box", "hint_visible"}


@pytest.fixture(scope="module")
def fork_world() -> World:
    """An east-west corridor with a branch leaving it at 45 degrees to the north-east: a fork, whose signs
    carry the diagonal arrows (straight_left, straight_right) that square buildings do not."""
    half = 1.2
    branch = affinity.rotate(box(0, -half, 12, half), 45, origin=(0, 0))
    plan = FloorPlan(
        name="test-fork",
        kind="office",
        free_space=shapely.union_all([box(-12, -half, 12, half), branch]),
        places=(
            Place("East", "named", (11.0, 0.0)),
            Place("West", "named", (-11.0, 0.0)),
            Place("North East", "named", (7.5, 7.5)),
        ),
    )
    return build_world(plan)


def _hint_crop(arrow: str, shade: float, rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """A crop as the hint gives it: the glyph's box with a tenth of its size of board round it, shaded and
    noisy."""
    margin = HintConfig().crop_margin
    inner = round(size / (1 + 2 * margin))
    crop = np.empty((size, size, 3), dtype=np.float64)
    crop[:] = SIGN_COLOR_RGB
    start = (size - inner) // 2
    crop[start : start + inner, start : start + inner] = arrow_glyph(arrow, inner)
    crop = crop * shade + rng.normal(0.0, 12.0, crop.shape)
    return np.clip(crop, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("arrow", ARROW_CLASSES)
def test_reads_every_glyph_drawn_with_noise_and_shade(arrow: str) -> None:
    rng = np.random.default_rng(ARROW_CLASSES.index(arrow))
    for shade in (0.5, 0.75, 1.0):
        for size in (64, 48):
            read, score = read_arrow(_hint_crop(arrow, shade, rng, size))
            assert read == arrow, (shade, size, read, score)
            assert score > 0.7


def test_reads_a_glyph_moved_and_squeezed_in_its_crop() -> None:
    rng = np.random.default_rng(5)
    for arrow in ARROW_CLASSES:
        crop = Image.fromarray(_hint_crop(arrow, 0.8, rng))
        squeezed = np.asarray(crop.resize((56, 64)))  # seen from the side, a glyph is narrower...
        moved = np.zeros_like(np.asarray(crop))
        moved[:] = SIGN_COLOR_RGB
        moved[:, 5:61] = squeezed  # ...and not quite in the middle of its crop
        assert read_arrow(moved)[0] == arrow


def test_a_blank_crop_reads_as_nothing() -> None:
    assert read_arrow(np.zeros((64, 64, 3), dtype=np.uint8)) == (None, 0.0)
    board = np.empty((64, 64, 3), dtype=np.uint8)
    board[:] = SIGN_COLOR_RGB
    assert read_arrow(board)[0] is None


def _front_views(world: World, off_normal_deg: float, distance: float = 2.5):
    """(face, row, pose, hint, depth) for every row whose glyph is the hint seen from ``distance`` in front of
    it, ``off_normal_deg`` to the side of its face's normal, looking at it."""
    renderer = FastRenderer(world.scene, CAMERA)
    finder = HintFinder(world.scene, CAMERA)
    for face in world.scene.sign_faces:
        for row, content in enumerate(face.rows):
            centre = finder.glyph_corners(face.index, row).mean(axis=0)
            away = face.normal_heading + math.radians(off_normal_deg)
            xy = centre[:2] + distance * heading_vector(away)
            if not world.grid.is_navigable(xy):
                continue
            pose = np.array([xy[0], xy[1], wrap_angle(away + math.pi)])
            _, depth = renderer.render(pose)
            hint = finder.find(pose, content.places[0], depth, renderer)
            if (hint.face, hint.row) == (face.index, row):  # not another sign, nearer or larger
                yield face, row, pose, hint, depth


@pytest.mark.parametrize("off_normal_deg", [0.0, 35.0, -35.0])
def test_reads_the_arrows_the_renderer_draws(small_building_world, fork_world, off_normal_deg: float) -> None:
    read, misread = set(), []
    for world in (small_building_world, fork_world):
        for face, row, _, hint, _ in _front_views(world, off_normal_deg):
            arrow = face.rows[row].arrow
            got, score = read_arrow(hint.crop)
            read.add(arrow)
            if got != arrow or score < RuleAgentConfig().min_read_score:
                misread.append((world.scene.scene_id, face.index, row, arrow, got, round(score, 2)))
    assert not misread
    if off_normal_deg == 0.0:
        assert read == set(ARROW_CLASSES)
    else:  # from the side, walls hide some signs
        assert len(read) >= 4


def test_places_sign_faces_from_the_depth_inside_the_hint_box(small_building_world, fork_world) -> None:
    geometry = DepthGeometry(CAMERA.height, CAMERA.width, RuleAgentConfig())
    facing_errors = []
    for world in (small_building_world, fork_world):
        for off_normal_deg in (0.0, 30.0):
            for face, _, pose, hint, depth in _front_views(world, off_normal_deg):
                centre, facing, mount = geometry.sign_face(depth, hint.box)
                c, s = math.cos(pose[2]), math.sin(pose[2])
                position = pose[:2] + np.array([c * centre[0] - s * centre[1], s * centre[0] + c * centre[1]])
                glyph_xy = np.array(face.center[:2])
                assert np.linalg.norm(position - glyph_xy) < 0.2
                assert mount == face.mount
                facing_errors.append(abs(wrap_angle(facing + pose[2] - face.normal_heading)))
    assert len(facing_errors) > 40
    # A face turned from the wall it is on shows some wall inside its box: a few degrees off at worst.
    assert np.median(facing_errors) < math.radians(1.0) and max(facing_errors) < math.radians(8.0)


def _outline(x0: float, y0: float, x1: float, y1: float, step: float = 0.1) -> np.ndarray:
    """Points every ``step`` along the walls of the box [x0, x1] x [y0, y1], as a scan sees them."""
    xs, ys = np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step)
    return np.concatenate(
        [
            np.stack([xs, np.full_like(xs, y0)], 1),
            np.stack([xs, np.full_like(xs, y1)], 1),
            np.stack([np.full_like(ys, x0), ys], 1),
            np.stack([np.full_like(ys, x1), ys], 1),
        ]
    )


def test_a_wall_arrival_marks_the_middle_of_its_room_or_the_start_of_a_dead_end() -> None:
    config = RuleAgentConfig()
    mark = Sighting(
        np.array([2.0, 0.0]), math.pi / 2, "wall", "arrival", 0
    )  # on the south wall, facing north
    room = _outline(0.0, 0.0, 4.0, 5.6)  # 4 m wide, 5.6 m deep: the middle is 2.8 m in front of the mark
    assert np.allclose(arrival_goal(mark, room, None, config), [2.0, 2.8], atol=0.11)
    corridor = _outline(0.8, 0.0, 3.2, 30.0)
    corridor = corridor[corridor[:, 1] < 12.0]  # a dead end 2.4 m wide, seen for 12 m
    assert np.allclose(arrival_goal(mark, corridor, None, config), [2.0, 1.25], atol=0.11)
    hanging = Sighting(np.array([2.0, 0.0]), math.pi / 2, "hanging", "arrival", 0)
    assert np.allclose(arrival_goal(hanging, room, None, config), [2.0, config.hanging_goal_m])


def test_a_dead_end_read_a_few_degrees_off_its_normal_is_still_a_dead_end() -> None:
    """The mark's normal read 1-5 degrees off (as the agent reads it) drifts towards a side wall, and the
    clearance along it falls slowly from the plateau: that is no far wall, and the goal stays at the
    plateau's start, not the middle of a room that is not there."""
    corridor = _outline(0.8, 0.0, 3.2, 30.0)
    corridor = corridor[corridor[:, 1] < 12.0]  # a dead end 2.4 m wide, seen for 12 m
    for rise in (0.1, 0.5):
        for degrees in (-5, -3, -1, 1, 2, 3, 5):
            mark = Sighting(np.array([2.0, 0.0]), math.pi / 2 + math.radians(degrees), "wall", "arrival", 0)
            goal = arrival_goal(mark, corridor, None, RuleAgentConfig(wall_goal_rise=rise))
            assert 1.1 < goal[1] < 1.3, (rise, degrees, goal)


def test_wall_goal_rise_decides_how_slow_a_rise_still_leads_into_the_room() -> None:
    """A mark on the end wall of a room whose side wall runs off at a slant: along the mark's normal the
    clearance rises by about 0.29 m a metre until the far wall. At 0.5 a metre (the default before
    session 36) that is no rise, and the goal is put at the near end of the range; at the default (0.1)
    the rise is followed into the room."""
    mark = Sighting(np.array([0.0, 0.0]), 0.0, "wall", "arrival", 0)  # on the wall x = 0, facing +x
    xs = np.arange(0.0, 8.0, 0.05)
    walls = np.concatenate(
        [
            np.stack([np.zeros(60), np.linspace(-3.0, 3.0, 60)], 1),  # the mark's own wall
            np.stack([xs, 0.6 + 0.3 * xs], 1),  # the slanted side wall
            np.stack([np.full(60, 6.0), np.linspace(-3.0, 3.0, 60)], 1),  # the far wall
        ]
    )
    low, high = RuleAgentConfig().wall_goal_range_m
    steep = arrival_goal(mark, walls, None, RuleAgentConfig(wall_goal_rise=0.5))
    default = arrival_goal(mark, walls, None, RuleAgentConfig())
    assert steep[0] == pytest.approx(low) and abs(steep[1]) < 1e-9
    assert 2.5 < default[0] <= high and abs(default[1]) < 1e-9
    with pytest.raises(ValueError, match="wall_goal_rise must be"):
        RuleAgentConfig(wall_goal_rise=-0.1)
    with pytest.raises(ValueError, match="wall_goal_rise must be in"):
        RuleAgentConfig(wall_goal_rise=11.0)


def test_is_registered_and_not_privileged() -> None:
    agent = make_agent("rule")
    assert isinstance(agent, RuleAgent) and agent.privileged is False
    assert make_agent("rule", stop_radius=0.3).config.stop_radius == 0.3
    with pytest.raises(ValueError, match="hfov_deg"):
        RuleAgentConfig(hfov_deg=5.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("stop_radius", True),  # a bool is not a number, though Python counts it as an int
        ("stop_radius", "0.3"),
        ("min_read_score", float("nan")),
        ("novelty_weight", -1.0),
        ("give_up_steps", 2.5),
        ("give_up_steps", -1),
        ("detour_steps", False),
        ("wall_goal_range_m", 3.0),
        ("wall_goal_range_m", (1.0, "far")),
    ],
)
def test_config_refuses_values_of_the_wrong_kind(field: str, value) -> None:
    with pytest.raises(ValueError, match=f"RuleAgentConfig.{field} must be"):
        RuleAgentConfig(**{field: value})
    with pytest.raises(SignnavError, match=f"rule agent: RuleAgentConfig.{field} must be"):
        make_agent("rule", **{field: value})


def test_config_takes_a_json_list_as_a_pair_and_numpy_numbers() -> None:
    listed = RuleAgentConfig(wall_goal_range_m=[1.0, 3.0])  # what --agent-set's JSON gives
    assert listed.wall_goal_range_m == (1.0, 3.0) and listed == RuleAgentConfig(wall_goal_range_m=(1.0, 3.0))
    assert hash(listed) == hash(RuleAgentConfig(wall_goal_range_m=(1.0, 3.0)))
    config = RuleAgentConfig(stop_radius=np.float32(0.2), give_up_steps=np.int64(30))
    assert config.stop_radius == pytest.approx(0.2) and config.give_up_steps == 30


def _run(sim: Simulator, agent, episode, max_steps: int = 500) -> tuple[bool, int]:
    """Run ``agent`` through ``episode``, showing it an observation of exactly the five keys and an episode
    that holds nothing but its destination's name; (success, steps)."""
    sim.reset(sim.assets, episode)
    agent.reset(episode.goal.place)
    for steps in range(1, max_steps + 1):
        rgb, depth, hint = sim.frame()
        observation = {
            "rgb": rgb,
            "depth": depth[..., None],
            "hint": hint.crop,
            "hint_box": hint.feature,
            "hint_visible": int(hint.visible),
        }
        assert set(observation) == OBSERVATION_KEYS
        outcome = sim.step(agent.act(observation))
        if outcome.stopped:
            return sim.succeeded(), steps
    return False, max_steps


@pytest.fixture(scope="module")
def building_sim(small_building_world) -> tuple[Simulator, list]:
    sim = Simulator(SimConfig())
    sim.assets = SceneAssets(small_building_world.scene, SimConfig())
    world = small_building_world
    sampler = EpisodeSampler(world.scene.scene_id, world.scene.plan.places, world.grid, world.planner)
    episodes = sampler.sample(
        8, EpisodeSamplingConfig(min_geodesic=5.0, max_geodesic=15.0), np.random.default_rng(7)
    )
    return sim, episodes


@pytest.mark.parametrize("index", range(8))
def test_follows_the_signs_to_the_goal(building_sim, index: int) -> None:
    """Episodes 5 to 15 m long to the stairs at the end of a stub, the room behind a door and the dead end of
    the north corridor; each takes the agent 100 to 220 steps, and it stops within 0.5 m of the goal (its
    estimate of the goal within ``stop_radius``, 0.15 m; at 0.45 m, the radius before session 36, seven
    of the eight stops are farther)."""
    sim, episodes = building_sim
    success, steps = _run(sim, make_agent("rule"), episodes[index])
    assert success, (episodes[index].goal.place, steps)
    assert sim.distance_to_goal() < 0.5, (episodes[index].goal.place, sim.distance_to_goal())


def test_does_not_stop_without_an_arrival_mark() -> None:
    agent = make_agent("rule")
    agent.reset("Stairs")
    blank = {
        "rgb": np.zeros((128, 128, 3), np.uint8),
        "depth": np.full((128, 128, 1), 10.0, np.float32),
        "hint": np.zeros((64, 64, 3), np.uint8),
        "hint_box": np.zeros(5, np.float32),
        "hint_visible": 0,
    }
    assert 0 not in {agent.act(blank) for _ in range(200)}  # open space and no sign: it searches
