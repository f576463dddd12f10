"""benchmarks/stop_distance.py on the tiny dataset: where the oracle stops, and a stop moved onto the mark."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

from signnav.cli import main as signnav_main
from signnav.evaluation.records import RECORD_FIELDS
from signnav.scenes.io import load_scene

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "stop_distance.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300)


def test_stop_distance_measures_from_the_destinations_mark(tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "oracle"
    argv = ["eval", "--agent", "oracle", "--data", str(tiny_dataset), "--split", "val_seen"]
    assert signnav_main([*argv, "--episodes", "4", "--out", str(out), "--workers", "1", "--quiet"]) == 0
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert all(r["success"] and r["end"] == "stop" for r in records)

    # The same records with the first one's stop moved onto its destination's arrival mark, as a failure.
    scene = load_scene(tiny_dataset / "scenes" / f"{records[0]['scene_id']}.json")
    marks = [
        face.center[:2]
        for face in scene.sign_faces
        if any(row.arrow == "arrival" and records[0]["destination"] in row.places for row in face.rows)
    ]
    mark = marks[0]
    moved = dict(records[0], success=False, path=[*records[0]["path"], list(mark)])
    (tmp_path / "moved").mkdir()
    lines = [json.dumps(moved), *map(json.dumps, records[1:])]
    (tmp_path / "moved" / "episodes.jsonl").write_text("\n".join(lines) + "\n")

    done = _run("--data", str(tiny_dataset), "--eval", str(out), "--eval", str(tmp_path / "moved"))
    assert done.returncode == 0, done.stderr
    data, oracle, changed = (json.loads(line) for line in done.stdout.splitlines())
    scenes = [load_scene(path) for path in sorted((tiny_dataset / "scenes").glob("*.json"))]
    assert data["places_with_a_mark"] == sum(len(s.plan.places) for s in scenes)  # every place has its mark
    assert oracle["success"]["stops"] == 4 and oracle["failure"]["stops"] == 0
    assert oracle["success"]["over_5m_from_mark"] == 0
    # The oracle stops within the goal's 1 m radius, so within 1 m of the goal's distance from the mark.
    assert abs(oracle["success"]["stop_to_mark_m"][1] - oracle["success"]["goal_to_mark_m"][1]) <= 1.0
    assert changed["success"]["stops"] == 3 and changed["failure"]["stops"] == 1
    assert changed["failure"]["stop_to_mark_m"] == [0.0, 0.0, 0.0]
    assert changed["failure"]["stop_minus_goal_m"][1] == -changed["failure"]["goal_to_mark_m"][1]
    goal = next(p.position for p in scene.plan.places if p.name == records[0]["destination"])
    assert changed["failure"]["goal_to_mark_m"][1] == round(min(math.dist(goal, m) for m in marks), 2)


def test_stop_distance_refuses_a_folder_without_scenes(tmp_path: Path) -> None:
    done = _run("--data", str(tmp_path), "--eval", str(tmp_path))
    assert done.returncode == 1
    assert done.stderr.strip() == f"{tmp_path}: no scenes/*.json here (a `signnav dataset build` folder)"


def test_stop_distance_refuses_records_of_scenes_the_dataset_lacks(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    record = {field: 0 for field in RECORD_FIELDS}  # a whole record, of a building the dataset lacks
    record.update(episode_id=5, scene_id="elsewhere-00", end="stop", path=[[0.0, 0.0]])
    (tmp_path / "eval").mkdir()
    (tmp_path / "eval" / "episodes.jsonl").write_text(json.dumps(record) + "\n")
    done = _run("--data", str(tiny_dataset), "--eval", str(tmp_path / "eval"))
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stderr.strip().endswith("episode 5 is in scene 'elsewhere-00', which --data lacks")
