"""benchmarks/oracle_ties.py: its redone weighing gives the oracle's action, tells a tie between a left and a
right turn and a half turn, and replays a store's episodes to their stored labels."""

from __future__ import annotations

import importlib.util
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from signnav.env.config import sim_config
from signnav.env.data import Dataset
from signnav.episodes.sampling import EpisodeSampler, EpisodeSamplingConfig
from signnav.geometry import Action, Pose2, wrap_angle
from signnav.sim.oracle import Oracle, OracleConfig
from signnav.training.data import START_ACTION, EpisodeSequence
from signnav.training.store import FrameStore

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "oracle_ties.py"
SIZE = 8


def _module():
    spec = importlib.util.spec_from_file_location("oracle_ties", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_redone_choice_is_the_oracles_action_everywhere(small_building_world) -> None:
    choice = _module().choice
    world = small_building_world
    goals = [np.asarray(place.position) for place in world.scene.plan.places[:3]]
    rng = np.random.default_rng(0)
    cells = np.argwhere(world.grid.navigable)
    checked = 0
    for goal in goals:
        oracle = Oracle(world.grid, goal)
        for x, y in world.grid.to_world(cells[rng.choice(len(cells), 60, replace=False)]):
            pose = Pose2(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
            assert choice(oracle, pose)[0] == int(oracle.action(pose))
            checked += 1
    assert checked == 180
    # On and near reference paths too, where the path's rule (and its fall-back to the geodesic one) decides.
    sampler = EpisodeSampler("test-building", world.scene.plan.places, world.grid, world.planner)
    config = EpisodeSamplingConfig(min_geodesic=4.0, max_geodesic=20.0)
    on_path = 0
    for episode in sampler.sample(4, config, np.random.default_rng(3)):
        oracle = Oracle(world.grid, episode.goal.position, episode.reference_path)
        for point in np.asarray(episode.reference_path)[:, :2]:
            for offset in (0.0, 0.3, 0.8):
                xy = point + rng.uniform(-offset, offset, 2)
                if not world.grid.is_navigable(xy[None])[0]:
                    continue
                pose = Pose2(float(xy[0]), float(xy[1]), float(rng.uniform(-math.pi, math.pi)))
                assert choice(oracle, pose)[0] == int(oracle.action(pose))
                on_path += oracle.distance_to_path(xy) <= oracle.config.on_path_m
    assert on_path > 20


def test_a_tie_and_a_half_turn_are_told_apart(plus_world) -> None:
    choice = _module().choice
    oracle = Oracle(plus_world.grid, np.array([-9.0, 0.0]))  # from the east arm: straight west
    # Facing east: west is a half turn, but 165 degrees to the left and to the right are within the slack
    # too: a tie between 11 turns each way, broken to the left.
    assert choice(oracle, Pose2(5.0, 0.0, 0.0)) == (int(Action.TURN_LEFT), True, False)
    # Facing north, the nearest good heading is to the left only.
    assert choice(oracle, Pose2(5.0, 0.0, math.pi / 2)) == (int(Action.TURN_LEFT), False, False)
    assert choice(oracle, Pose2(5.0, 0.0, -math.pi / 2)) == (int(Action.TURN_RIGHT), False, False)
    assert choice(oracle, Pose2(5.0, 0.0, math.pi))[0] == int(Action.MOVE_FORWARD)
    # With no slack off the path only west itself is best: facing east that is the half turn.
    strict = Oracle(plus_world.grid, np.array([-9.0, 0.0]), config=OracleConfig(progress_slack=0.0))
    assert choice(strict, Pose2(5.0, 0.0, float(wrap_angle(0.0)))) == (int(Action.TURN_LEFT), True, True)


def _expert_sequence(dataset: Dataset, episode, sim) -> EpisodeSequence:
    """The oracle's own episode (frames blank, which the script does not read)."""
    assets = dataset.assets(episode.scene_id, sim)
    oracle = Oracle(assets.grid, episode.goal.position, episode.reference_path, sim.oracle, sim.motion)
    pose = Pose2(
        float(episode.start_position[0]), float(episode.start_position[1]), float(episode.start_heading)
    )
    actions = oracle.rollout(pose, max_actions=200).actions
    n = len(actions)
    executed = np.array([int(a) for a in actions], dtype=np.uint8)
    return EpisodeSequence(
        episode_id=episode.episode_id,
        scene_id=episode.scene_id,
        rgb=np.zeros((n, SIZE, SIZE, 3), np.uint8),
        depth=np.zeros((n, SIZE, SIZE, 1), np.float16),
        hint=np.zeros((n, SIZE, SIZE, 3), np.uint8),
        hint_box=np.zeros((n, 5), np.float32),
        hint_visible=np.zeros(n, np.uint8),
        oracle_actions=executed,
        actions=executed,
        previous_actions=np.concatenate([[START_ACTION], executed[:-1]]).astype(np.uint8),
        oracle_alternatives=executed,
    )


def test_the_script_replays_a_store_to_its_labels(tmp_path: Path, tiny_dataset: Path) -> None:
    sim = sim_config(width=SIZE, crop_size=SIZE)
    dataset = Dataset(tiny_dataset)
    store = FrameStore(tmp_path / "run" / "frames", data=tiny_dataset, split="train", sim=sim)
    store.add([_expert_sequence(dataset, e, sim) for e in dataset.episodes("train")[:3]], tag="expert")
    result = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path / "run"), "--data", str(tiny_dataset), "--episodes", "3"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    (row,) = [line.split(" | ") for line in result.stdout.splitlines()[2:]]
    assert row[0] == "| expert" and row[1] == "3" and int(row[2]) == store.frames
    assert row[-1] == "1.000 |"  # every replayed step gave the stored label
    missing = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path / "nothing"), "--data", str(tiny_dataset)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert missing.returncode == 2 and missing.stderr.startswith("oracle_ties:")
    assert missing.stderr.count("\n") == 1
    # Another dataset than the store's (here the same one with its manifest rewritten) is refused.
    other = tmp_path / "other"
    shutil.copytree(tiny_dataset, other)
    (other / "manifest.json").write_text((other / "manifest.json").read_text() + "\n")
    wrong = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path / "run" / "frames"), "--data", str(other)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert (
        wrong.returncode == 2 and "is not the dataset the store's episodes were collected on" in wrong.stderr
    )
    assert wrong.stderr.count("\n") == 1
