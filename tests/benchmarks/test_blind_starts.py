"""benchmarks/blind_starts.py on the tiny dataset: blind and sighted starts, and the folders it refuses."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

from signnav.cli import main as signnav_main
from signnav.env.config import EnvConfig, sim_config
from signnav.env.signnav_env import SignNavEnv
from signnav.geometry import Action
from signnav.runs.rollout import episode_seed

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "blind_starts.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300)


def _evaluate(data: Path, out: Path, agent: str, *more: str) -> None:
    argv = ["eval", "--agent", agent, "--data", str(data), "--split", "val_seen", "--episodes", "6"]
    assert signnav_main([*argv, "--out", str(out), "--workers", "1", "--quiet", *more]) == 0


def test_blind_starts_splits_the_episodes_by_what_a_full_turn_shows(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    _evaluate(tiny_dataset, tmp_path / "oracle", "oracle")
    _evaluate(tiny_dataset, tmp_path / "random", "random")
    done = _run("--eval", str(tmp_path / "oracle"), "--eval", str(tmp_path / "random"), "--width", "64")
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["episodes"] == 6 and out["width"] == 64 and out["split"] == "val_seen"
    starts = out["starts"]
    groups = {key.rsplit(" ", 1)[0] for key in starts}
    for start in ("blind", "sighted"):  # the kinds of building add up to all
        kinds = [starts[f"{g} {start}"]["episodes"] for g in groups - {"all"} if f"{g} {start}" in starts]
        assert sum(kinds) == starts.get(f"all {start}", {"episodes": 0})["episodes"]
    every = sum(cell["episodes"] for key, cell in starts.items() if key.startswith("all "))
    assert every == 6
    for cell in starts.values():  # the oracle reaches every goal
        assert cell["successes"]["oracle"] == cell["episodes"] >= cell["successes"]["random"]

    # Each start replayed by hand: the first frame and a full turn's left turns, as the evaluation's seed.
    spec = importlib.util.spec_from_file_location("blind_starts", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    env = SignNavEnv(EnvConfig(str(tiny_dataset), "val_seen", max_scenes=2, sim=sim_config(width=64)))
    records = [json.loads(line) for line in (tmp_path / "oracle" / "episodes.jsonl").read_text().splitlines()]
    sighted = 0
    for record in records:
        episode = env.episode_list[env.index_of(record["episode_id"])]
        observation, _ = env.reset(seed=episode_seed(0, episode), options={"episode_id": episode.episode_id})
        seen = [int(observation["hint_visible"])]
        for _ in range(24):
            observation, *_ = env.step(int(Action.TURN_LEFT))
            seen.append(int(observation["hint_visible"]))
        assert module.sees_a_sign(env, record["episode_id"], 0) == any(seen)
        sighted += any(seen)
    assert starts.get("all sighted", {"episodes": 0})["episodes"] == sighted


def test_blind_starts_refuses_folders_it_cannot_replay_as_one(tiny_dataset: Path, tmp_path: Path) -> None:
    _evaluate(tiny_dataset, tmp_path / "a", "oracle")
    _evaluate(tiny_dataset, tmp_path / "seed", "oracle", "--seed", "1")
    (tmp_path / "empty").mkdir()
    for args, message in (
        (("--eval", str(tmp_path / "a"), "--eval", str(tmp_path / "a")), "given twice"),
        (("--eval", str(tmp_path / "a"), "--eval", str(tmp_path / "seed")), "differs from"),
        (("--eval", str(tmp_path / "empty")), "no episodes.jsonl"),
        (("--eval", str(tmp_path / "a"), "--width", "2"), "--width must be at least 8"),
    ):
        done = _run(*args)
        assert done.returncode == 2 and done.stderr.startswith("blind_starts:"), done.stderr
        assert message in done.stderr and done.stderr.count("\n") == 1
