"""When the expert's episodes show a hint: the facts behind START's failure analysis (benchmarks/README.md,
"What the teacher-forced small START is short of").

Usage: python benchmarks/expert_hints.py --data runs/lsi --split val_seen --every 80 \
    [--eval runs/eval/some-start-run]

Runs the oracle (the expert) through every ``--every``-th episode of the split and prints, as JSON: the share
of its steps that come before any hint has been seen (labels no camera image explains), the share that come
more than 4, 8, 16 and 32 steps after the last hint seen (what a history of k steps cannot hold), and the
share of its STOPs with a hint in view. With ``--eval`` (a ``signnav eval`` folder of the same split), the SR
of that run split by when the expert's path first shows a hint: at the first step, later, or not within 60
steps.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from signnav.env.config import EnvConfig, sim_config
from signnav.env.signnav_env import SignNavEnv
from signnav.errors import SignnavError
from signnav.evaluation.runfolder import read_records

LOOK_AHEAD = 60  # expert steps searched for a first hint, for --eval


def expert_steps(env: SignNavEnv, episode_id: int) -> tuple[list[int], list[int]]:
    """The expert's actions through an episode and whether a hint was in view at each step."""
    observation, info = env.reset(options={"episode_id": episode_id})
    actions, visible = [], []
    while True:
        action = int(info["oracle_action"])
        actions.append(action)
        visible.append(int(observation["hint_visible"]))
        if action == 0:
            return actions, visible
        observation, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return actions, visible


def since_last_hint(visible: list[int]) -> np.ndarray:
    """Steps since a hint was last in view at each step; -1 before the first."""
    out, last = [], None
    for t, seen in enumerate(visible):
        last = t if seen else last
        out.append(-1 if last is None else t - last)
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="runs/lsi")
    parser.add_argument("--split", default="val_seen")
    parser.add_argument("--every", type=int, default=80, help="every N-th episode of the split")
    parser.add_argument("--width", type=int, default=96, help="image side (the small START's)")
    parser.add_argument("--eval", default=None, help="a signnav eval folder of the same split")
    args = parser.parse_args()
    if args.every < 1:
        parser.error("--every must be at least 1")
    env = SignNavEnv(EnvConfig(args.data, args.split, sim=sim_config(width=args.width)))  # type: ignore[arg-type]
    ids = [e.episode_id for e in env.episode_list][:: args.every]
    gaps, stops_seen = [], []
    for episode_id in ids:
        actions, visible = expert_steps(env, episode_id)
        gaps.append(since_last_hint(visible))
        stops_seen.append(actions[-1] == 0 and visible[-1] == 1)
    gap = np.concatenate(gaps)
    report = {
        "split": args.split,
        "episodes": len(ids),
        "expert_steps": int(len(gap)),
        "before_any_hint": round(float((gap < 0).mean()), 3),
        **{f"last_hint_over_{k}_steps_ago": round(float((gap > k).mean()), 3) for k in (4, 8, 16, 32)},
        "stops_with_a_hint_in_view": round(float(np.mean(stops_seen)), 3),
    }
    if args.eval:
        report["by_first_hint"] = _by_first_hint(env, args.eval)
    print(json.dumps(report, indent=1))


def _by_first_hint(env: SignNavEnv, folder: str) -> dict[str, dict[str, float]]:
    records = read_records(folder)  # SignnavError: not an eval folder
    never = f"not in {LOOK_AHEAD} steps"
    groups: dict[str, list[bool]] = {"at the first step": [], "later": [], never: []}
    for record in records:
        _, visible = expert_steps(env, int(record["episode_id"]))
        first = next((t for t, seen in enumerate(visible[:LOOK_AHEAD]) if seen), None)
        name = "at the first step" if first == 0 else "later" if first is not None else never
        groups[name].append(bool(record["success"]))
    return {
        name: {"episodes": len(group), "sr": round(float(np.mean(group)), 3) if group else 0.0}
        for name, group in groups.items()
    }


if __name__ == "__main__":
    try:
        main()
    except SignnavError as error:
        sys.exit(f"error: {error}")
