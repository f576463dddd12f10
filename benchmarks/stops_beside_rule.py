"""Where the START model says STOP, what the rule agent beside it makes of the goal.

Usage: .venv/bin/python benchmarks/stops_beside_rule.py --eval runs/eval/seen400/val_seen/h300 [--workers 2]

The START agent runs the rule agent beside its model (``explore``, ``look_again``, ``hand_over``), fed every
frame and told every action; once the rule agent has read the destination's arrival mark it keeps a goal in
front of it (in its own odometry), as it would make for it alone. Could that goal check the model's STOP,
which ends the episode wherever it falls? This replays a START ``signnav eval`` folder's episodes with its
config (data, split, seed, sensor settings, checkpoint, agent options; the rule agent must run beside the
model) and, at each STOP the model makes (not the rule agent after a hand-over), records the true distance
to the goal and the rule agent's: how far its goal is from where it thinks the robot is, and the mount of
the mark it read (``none``: it has read none). It prints one JSON line: the replayed SR (which must equal
the folder's), the stops by outcome (success or not) and by the rule agent's distance, and, for checks at a
few distances R, how many of the model's right and wrong STOPs a check "the rule agent puts the goal
farther than R" would have overruled. 400 val_seen episodes in about 8 minutes on 2 workers.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from signnav.errors import SignnavError
from signnav.evaluation import EvalConfig
from signnav.evaluation.evaluate import evaluation_env, make_evaluated_agent
from signnav.evaluation.replay import replay_episodes, start_folder_beside_rule
from signnav.geometry import Action
from signnav.runs.rollout import run_episode

BUCKETS = (0.6, 1.0, 1.5, 2.0)  # the rule agent's distances are put in [0, 0.6), [0.6, 1.0), ... [2.0, inf)
CHECKS = (0.6, 0.9, 1.2, 1.5)


def _bucket(distance: float | None) -> str:
    if distance is None:
        return "none"
    low = 0.0
    for edge in BUCKETS:
        if distance < edge:
            return f"{low:g}-{edge:g}"
        low = edge
    return f"{low:g}+"


def _replay(job: tuple[EvalConfig, list[int]]) -> list[dict[str, Any]]:
    """Run the folder's agent over ``ids``; one row per episode with the model's STOP, if it made one."""
    import torch

    torch.set_num_threads(1)
    config, ids = job
    agent = make_evaluated_agent(config)
    env = evaluation_env(config)
    act, rows = agent.act, []
    stops: list[dict[str, Any]] = []  # the model's STOPs of the episode under way

    def watched(observation: dict[str, Any]) -> int:
        action = act(observation)
        handed = agent.hand_over is not None and agent._steps > agent.hand_over  # noqa: SLF001
        if action == int(Action.STOP) and not handed:
            memory = agent._explorer.memory  # noqa: SLF001
            known = memory.arrival is not None and memory.goal is not None
            stops.append(
                {
                    "rule_m": float(np.linalg.norm(memory.goal - memory.pose[:2])) if known else None,
                    "mount": memory.arrival.mount if known else "none",
                }
            )
        return action

    agent.act = watched
    for episode_id in ids:
        stops.clear()
        rollout = run_episode(env, agent, episode_id, seed=config.seed)
        row = {"episode_id": int(episode_id), "success": rollout.success, "stop": None}
        if stops and rollout.end == "stop":
            row["stop"] = {**stops[-1], "true_m": float(rollout.distance_to_goal)}
        rows.append(row)
    return rows


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The model's STOPs of ``rows`` (as :func:`_replay` gives them) by outcome, mount and the rule agent's
    distance, and what a check at each of ``CHECKS`` would have overruled."""
    table: dict[str, collections.Counter] = {
        "success": collections.Counter(),
        "failure": collections.Counter(),
    }
    checks = {f"{r:g}": {"right_overruled": 0, "wrong_overruled": 0} for r in CHECKS}
    stopped = [row for row in rows if row["stop"] is not None]
    for row in stopped:
        stop = row["stop"]
        table["success" if row["success"] else "failure"][f"{stop['mount']} {_bucket(stop['rule_m'])}"] += 1
        for radius in CHECKS:
            if stop["rule_m"] is not None and stop["rule_m"] > radius:
                checks[f"{radius:g}"]["right_overruled" if row["success"] else "wrong_overruled"] += 1
    return {
        "model_stops": len(stopped),
        "stops": {k: dict(sorted(v.items())) for k, v in table.items()},
        "checks": checks,
    }


def tabulate(args: argparse.Namespace) -> dict[str, Any]:
    folder = Path(args.eval)
    records, config, _ = start_folder_beside_rule(folder, args.workers)
    rows = replay_episodes(_replay, config, sorted(records), args.workers)
    return {
        "folder": str(folder),
        "episodes": len(rows),
        "replayed_sr": sum(r["success"] for r in rows) / len(rows),
        "folder_sr": sum(bool(r["success"]) for r in records.values()) / len(records),
        "replayed_as_recorded": sum(bool(records[r["episode_id"]]["success"]) == r["success"] for r in rows),
        **summarise(rows),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eval", required=True, help="a START signnav eval folder")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)
    try:
        out = tabulate(args)
    except SignnavError as error:
        print(f"stops_beside_rule: {error}", file=sys.stderr)
        return 2
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
