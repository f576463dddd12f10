"""benchmarks/store_actions.py on a small store of hand-made episodes: per tag, the lengths, the step limit,
the oracle's and the executed actions' shares, and how often the oracle asked to stop."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from signnav.env.config import sim_config
from signnav.training.data import START_ACTION, EpisodeSequence
from signnav.training.store import FrameStore

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "store_actions.py"
SIZE = 8


def _sequence(episode_id: int, oracle: list[int], executed: list[int]) -> EpisodeSequence:
    n = len(oracle)
    actions = np.array(executed, dtype=np.uint8)
    return EpisodeSequence(
        episode_id=episode_id,
        scene_id="scene-0",
        rgb=np.zeros((n, SIZE, SIZE, 3), np.uint8),
        depth=np.zeros((n, SIZE, SIZE, 1), np.float16),
        hint=np.zeros((n, SIZE, SIZE, 3), np.uint8),
        hint_box=np.zeros((n, 5), np.float32),
        hint_visible=np.zeros(n, np.uint8),
        oracle_actions=np.array(oracle, dtype=np.uint8),
        actions=actions,
        previous_actions=np.concatenate([[START_ACTION], actions[:-1]]).astype(np.uint8),
        oracle_alternatives=np.array(oracle, dtype=np.uint8),
    )


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=120)


def test_store_actions_counts_each_collection(tmp_path: Path, tiny_dataset: Path) -> None:
    run = tmp_path / "run"
    sim = sim_config(width=SIZE, crop_size=SIZE, max_steps=4)
    store = FrameStore(run / "frames", data=tiny_dataset, split="train", sim=sim)
    # The expert: executed is the oracle's, and each episode ends with its STOP.
    store.add([_sequence(0, [1, 1, 0], [1, 1, 0]), _sequence(1, [2, 0], [2, 0])], tag="expert")
    # A policy that spins: four turns right (the step limit) where the oracle asked left, and one stop.
    store.add([_sequence(0, [2, 2, 2, 2], [3, 3, 3, 3]), _sequence(1, [1, 0], [1, 0])], tag="dagger-1")
    result = _run(str(run))
    assert result.returncode == 0, result.stderr
    rows = [line.split(" | ") for line in result.stdout.splitlines()[2:]]
    assert [row[0] for row in rows] == ["| expert", "| dagger-1"]
    expert, dagger = rows
    assert expert[1:5] == ["2", "5", "2 / 3", "0.000"]
    assert expert[5] == expert[6] == "0.400 / 0.400 / 0.200 / 0.000" and expert[7:] == ["0.000", "1.000 |"]
    assert dagger[1:5] == ["2", "6", "3 / 4", "0.500"]
    assert dagger[5] == "0.167 / 0.167 / 0.667 / 0.000" and dagger[6] == "0.167 / 0.167 / 0.000 / 0.667"
    assert dagger[7:] == ["0.667", "0.500 |"]
    assert "at 4 steps" in result.stdout.splitlines()[0]
    # --every 2: the first episode of each tag only.
    every = _run(str(run / "frames"), "--every", "2")
    assert every.returncode == 0, every.stderr
    assert [line.split(" | ")[1:3] for line in every.stdout.splitlines()[2:]] == [["1", "3"], ["1", "4"]]


def test_store_actions_refuses_a_folder_without_a_store(tmp_path: Path) -> None:
    result = _run(str(tmp_path))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.startswith("store_actions: ") and len(result.stderr.strip().splitlines()) == 1
