"""Where an agent stops: its distance from the destination's arrival mark, beside the goal's.

Usage: .venv/bin/python benchmarks/stop_distance.py --data runs/willow-data \
    --eval runs/eval/A/val_unseen/start [--eval ...]

A place's goal point is not on its arrival mark. The signage (``signnav.signage.placement``) puts the mark
ahead of the goal along the way walkers arrive: on the first wall within 4 m (in the lsi preset 1.2 to 3.9
m from the goal), or, with no wall there, hanging exactly 1.5 m beyond it. An agent that sees only the mark
must judge how far in front of it to stop. For the dataset's scenes this prints the goal-to-mark distances
of every place with a mark, and for each `signnav eval` folder (its ``episodes.jsonl``), for its stops that
succeeded and for those that did not: the quartiles of the distance from where the agent stopped to the
destination's nearest mark, of the goal's distance from it, and of their difference (stop minus goal:
positive for a stop farther from the mark than the goal), and how many stops were more than 5 m from the
mark (somewhere else, not short of the goal). It reads only the records and the scenes' JSON, so it runs
in a second or two.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from signnav.errors import SignnavError
from signnav.evaluation.runfolder import read_records
from signnav.scenes.io import load_scene
from signnav.scenes.semantics import Scene


def marks_by_place(scene: Scene) -> dict[str, list[tuple[float, float]]]:
    """The (x, y) of every arrival mark of each place in ``scene``."""
    marks: dict[str, list[tuple[float, float]]] = {}
    for face in scene.sign_faces:
        for row in face.rows:
            if row.arrow == "arrival":
                for place in row.places:
                    marks.setdefault(place, []).append((face.center[0], face.center[1]))
    return marks


def goal_to_mark(scene: Scene) -> dict[str, float]:
    """For each place of ``scene`` with an arrival mark, the distance from its goal point to the nearest."""
    marks = marks_by_place(scene)
    return {
        place.name: min(math.dist(place.position, m) for m in marks[place.name])
        for place in scene.plan.places
        if place.name in marks
    }


def quartiles(values: list[float]) -> list[float] | None:
    if not values:
        return None
    return [round(float(q), 2) for q in np.quantile(values, [0.25, 0.5, 0.75])]


def summarise(folder: Path, scenes: dict) -> dict:
    """The stops of one eval folder; ``scenes``: scene id -> (its marks by place, goal-to-mark distances)."""
    stops: dict[str, list[tuple[float, float]]] = {"success": [], "failure": []}
    try:
        rows = read_records(folder)
    except SignnavError as error:
        raise SystemExit(str(error)) from None
    for row in rows:
        if row["scene_id"] not in scenes:
            raise SystemExit(
                f"{folder}: episode {row['episode_id']} is in scene {row['scene_id']!r}, which --data lacks"
            )
        if row["end"] != "stop" or not row["path"]:
            continue
        marks_of, goals = scenes[row["scene_id"]]
        marks = marks_of.get(row["destination"])
        if not marks:
            continue
        stop = row["path"][-1]
        to_mark = min(math.dist(stop, m) for m in marks)
        stops["success" if row["success"] else "failure"].append((to_mark, goals[row["destination"]]))
    return {
        "eval": str(folder),
        **{
            outcome: {
                "stops": len(pairs),
                "stop_to_mark_m": quartiles([a for a, _ in pairs]),
                "goal_to_mark_m": quartiles([b for _, b in pairs]),
                "stop_minus_goal_m": quartiles([a - b for a, b in pairs]),
                "over_5m_from_mark": sum(a > 5.0 for a, _ in pairs),
            }
            for outcome, pairs in stops.items()
        },
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", required=True, type=Path, help="the dataset folder the evals ran on")
    parser.add_argument("--eval", action="append", required=True, type=Path, help="a split/agent eval folder")
    args = parser.parse_args(argv)
    files = sorted((args.data / "scenes").glob("*.json"))
    if not files:
        raise SystemExit(f"{args.data}: no scenes/*.json here (a `signnav dataset build` folder)")
    try:
        loaded = [load_scene(f) for f in files]
    except SignnavError as error:
        raise SystemExit(str(error)) from None
    scenes = {scene.scene_id: (marks_by_place(scene), goal_to_mark(scene)) for scene in loaded}
    distances = [d for _, goals in scenes.values() for d in goals.values()]
    print(
        json.dumps(
            {
                "data": str(args.data),
                "places_with_a_mark": len(distances),
                "goal_to_mark_m": quartiles(distances),
                "range_m": [round(min(distances), 2), round(max(distances), 2)] if distances else None,
            }
        )
    )
    for folder in args.eval:
        print(json.dumps(summarise(folder, scenes)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
