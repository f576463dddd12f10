"""The named noise profiles: each sets the numbers it documents, and those numbers do what they say."""

from __future__ import annotations

import math
import typing

import numpy as np
import pytest
from shapely.geometry import box

from signnav.geometry import Action, Pose2
from signnav.scenes.floorplan import FloorPlan, Place
from signnav.scenes.semantics import Scene, SignFace, SignRow
from signnav.sim.agent import MotionConfig, step
from signnav.sim.camera import CameraConfig
from signnav.sim.hints import HintConfig, HintFinder
from signnav.sim.noise import NOISE_NAMES, NOISE_PROFILES, NoiseName, noise_profile, with_noise
from signnav.sim.render_fast import FastRenderer
from signnav.sim.simulator import SimConfig

DRAWS = 400


def test_the_profiles_are_the_documented_ones() -> None:
    assert (
        NOISE_NAMES == typing.get_args(NoiseName) == tuple(NOISE_PROFILES) == ("clean", "realistic", "harsh")
    )
    realistic = with_noise(SimConfig(), "realistic")
    assert (realistic.hints.miss_rate, realistic.hints.box_jitter, realistic.hints.wrong_row_rate) == (
        0.10,
        0.05,
        0.05,
    )
    assert (realistic.motion.forward_noise, realistic.motion.turn_noise, realistic.depth_noise) == (
        0.1,
        0.1,
        0.02,
    )
    harsh = with_noise(SimConfig(), "harsh")
    for name in ("miss_rate", "box_jitter", "wrong_row_rate"):
        assert getattr(harsh.hints, name) > getattr(realistic.hints, name)
    assert harsh.motion.forward_noise > realistic.motion.forward_noise and harsh.depth_noise > 0.02
    # A profile replaces the noise and keeps everything else; clean takes all noise away.
    custom = SimConfig(camera=CameraConfig(width=224, height=224), hints=HintConfig(crop_from="observation"))
    noisy = with_noise(custom, "harsh")
    assert noisy.camera == custom.camera and noisy.hints.crop_from == "observation"
    assert with_noise(noisy, "clean") == custom
    with pytest.raises(ValueError, match="profiles are clean, realistic, harsh"):
        noise_profile("bogus")


def _three_row_sign() -> Scene:
    """A 12 m x 4 m hall with a hanging sign at (10, 2) facing west: rows for 'A', 'Goal' and 'B'."""
    places = (
        Place("Goal", "named", (11.0, 1.0)),
        Place("A", "named", (11.0, 3.0)),
        Place("B", "named", (1.0, 2.0)),
    )
    plan = FloorPlan(name="three-rows", kind="office", free_space=box(0, 0, 12, 4), places=places)
    rows = (SignRow("left", ("A",)), SignRow("right", ("Goal",)), SignRow("back", ("B",)))
    return Scene(
        plan, sign_faces=(SignFace(0, None, None, "hanging", (10.0, 2.0, 2.1), math.pi, 0.5, 0.8, rows),)
    )


@pytest.mark.parametrize("name", ["realistic", "harsh"])
def test_a_profiles_hint_noise_misses_jitters_and_misreads_at_its_rates(name: str) -> None:
    profile = NOISE_PROFILES[name]
    scene, camera = _three_row_sign(), CameraConfig()
    renderer = FastRenderer(scene, camera)
    pose = np.array([7.5, 2.0, 0.0])
    _, depth = renderer.render(pose)
    truth = HintFinder(scene, camera).find(pose, "Goal", depth, renderer)
    assert truth.visible and truth.row == 1
    finder = HintFinder(scene, camera, with_noise(SimConfig(), name).hints)
    rng = np.random.default_rng(0)
    hints = [finder.find(pose, "Goal", depth, renderer, rng) for _ in range(DRAWS)]
    seen = [h for h in hints if h.visible]
    # Binomial counts within four standard deviations of the profile's rate.
    missed = DRAWS - len(seen)
    assert abs(missed - DRAWS * profile.miss_rate) < 4 * math.sqrt(DRAWS * profile.miss_rate) + 2
    wrong = sum(h.row != 1 for h in seen)
    expected = len(seen) * profile.wrong_row_rate
    assert abs(wrong - expected) < 4 * math.sqrt(expected) + 2
    # Box edges of the right row move by the profile's fraction of the box's size.
    size = truth.box[2] - truth.box[0]
    edges = np.array([h.box[0] for h in seen if h.row == 1 and h.box[0] > 0])
    assert np.std(edges - truth.box[0]) / size == pytest.approx(profile.box_jitter, rel=0.2)


@pytest.mark.parametrize("name", ["realistic", "harsh"])
def test_a_profiles_actuation_noise_is_its_fraction_of_a_step(plus_world, name: str) -> None:
    motion = with_noise(SimConfig(), name).motion
    rng = np.random.default_rng(1)
    start = Pose2(-5.0, 0.0, 0.0)  # in the middle of a long corridor, facing along it: nothing to hit
    lengths = [
        step(plus_world.grid, start, Action.MOVE_FORWARD, motion, rng).pose.x + 5.0 for _ in range(DRAWS)
    ]
    turns = [step(plus_world.grid, start, Action.TURN_LEFT, motion, rng).pose.heading for _ in range(DRAWS)]
    clean = MotionConfig()
    assert np.mean(lengths) == pytest.approx(clean.forward_step, rel=0.05)
    assert np.std(lengths) / clean.forward_step == pytest.approx(NOISE_PROFILES[name].forward_noise, rel=0.15)
    assert np.std(turns) / clean.turn_angle == pytest.approx(NOISE_PROFILES[name].turn_noise, rel=0.15)
