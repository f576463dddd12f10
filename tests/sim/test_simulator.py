"""The simulator's knobs a user turns: agent radius, actuation and depth noise, the step limit."""

from __future__ import annotations

import numpy as np
import pytest

from signnav.episodes.sampling import EpisodeSampler, EpisodeSamplingConfig
from signnav.sim.agent import MotionConfig
from signnav.sim.simulator import SceneAssets, SimConfig, Simulator, episode_step_limit, oracle_step_count


@pytest.fixture(scope="module")
def episode(small_building_world):
    world = small_building_world
    sampler = EpisodeSampler(world.scene.scene_id, world.scene.plan.places, world.grid, world.planner)
    return sampler.sample(
        1, EpisodeSamplingConfig(min_geodesic=6.0, max_geodesic=10.0), np.random.default_rng(4)
    )[0]


def test_a_wider_agent_has_less_room(small_building_world) -> None:
    narrow = SceneAssets(small_building_world.scene, SimConfig())
    wide = SceneAssets(small_building_world.scene, SimConfig(agent_radius=0.35))
    assert narrow.grid.agent_radius == pytest.approx(0.2) and wide.grid.agent_radius == pytest.approx(0.35)
    assert wide.grid.navigable_area_m2 < 0.95 * narrow.grid.navigable_area_m2
    assert not (wide.grid.navigable & ~narrow.grid.navigable).any()


def _run(assets, episode, config, seed, actions):
    sim = Simulator(config)
    sim.reset(assets, episode, np.random.default_rng(seed))
    poses, depths = [], []
    for action in actions:
        sim.step(action)
        poses.append(sim.pose_array())
        depths.append(sim.frame()[1].copy())
    return np.array(poses), depths


def test_noise_is_off_by_default_and_seeded_when_on(small_building_world, episode) -> None:
    actions = [1, 1, 2, 1, 3, 1, 1]
    clean = SimConfig()
    assets = SceneAssets(small_building_world.scene, clean)
    a, da = _run(assets, episode, clean, 0, actions)
    b, db = _run(assets, episode, clean, 1, actions)
    assert np.array_equal(a, b) and all(np.array_equal(x, y) for x, y in zip(da, db, strict=True))
    noisy = SimConfig(motion=MotionConfig(forward_noise=0.2, turn_noise=0.2), depth_noise=0.05)
    c, dc = _run(assets, episode, noisy, 7, actions)
    d, dd = _run(assets, episode, noisy, 7, actions)
    e, _ = _run(assets, episode, noisy, 8, actions)
    assert np.array_equal(c, d) and all(np.array_equal(x, y) for x, y in zip(dc, dd, strict=True))
    assert not np.allclose(c, a) and not np.allclose(c, e)
    assert not np.array_equal(dc[-1], da[-1]) and dc[-1].max() <= noisy.camera.max_depth


def test_the_step_limit_truncates(small_building_world, episode) -> None:
    config = SimConfig(max_steps=3, step_limit_factor=0.0)
    sim = Simulator(config)
    sim.reset(SceneAssets(small_building_world.scene, config), episode)
    outcomes = [sim.step(2) for _ in range(3)]
    assert [o.truncated for o in outcomes] == [False, False, True]
    assert not any(o.stopped for o in outcomes)
    assert sim.info()["max_steps"] == 3


def test_the_step_limit_is_per_episode(small_building_world, episode) -> None:
    # VLN-CE's 500 for an episode the oracle does in fewer than 500 / 3 actions; three times the oracle's
    # count for a longer one (here made longer by a floor of 10 actions).
    needed = oracle_step_count(episode)
    forward = int(np.ceil(episode.reference_length_m / 0.25))
    assert forward < needed <= forward + 30
    assert episode_step_limit(episode, SimConfig()) == max(500, 3 * needed)
    assert episode_step_limit(episode, SimConfig(max_steps=10)) == 3 * needed
    assert episode_step_limit(episode, SimConfig(max_steps=10, step_limit_factor=0.0)) == 10
    config = SimConfig(max_steps=10)
    sim = Simulator(config)
    sim.reset(SceneAssets(small_building_world.scene, config), episode)
    outcomes = [sim.step(2) for _ in range(3 * needed)]
    assert [o.truncated for o in outcomes].index(True) == 3 * needed - 1
    with pytest.raises(ValueError, match="action must be"):
        sim.step(5)
