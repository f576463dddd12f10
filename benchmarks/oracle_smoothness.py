"""How often the expert changes action, how many steps it takes, and how closely it follows the reference
path (NDTW), for a few expert settings: what a policy imitating it has to predict.

Usage: .venv/bin/python benchmarks/oracle_smoothness.py --data runs/lsi --split val_seen --every 100

The default expert (:class:`~signnav.sim.oracle.OracleConfig`) steers to a point 0.25 m along the path and
turns as soon as another heading is closer to it, so it changes action at most of its steps, zigzagging in
15-degree turns about a path the camera does not show. A longer look-ahead and a heading slack (the current
heading kept while it is within the slack of the best) make it smoother. ``--expert NAME=JSON`` adds a
setting (OracleConfig fields; radians for ``heading_slack``). One JSON line per setting.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

import numpy as np

from signnav.agents import make_agent
from signnav.env.config import sim_config
from signnav.env.signnav_env import SignNavEnv
from signnav.evaluation.records import episode_record
from signnav.runs.rollout import run_episode
from signnav.sim.oracle import OracleConfig

SETTINGS = {
    "default": {},
    "lookahead 1 m": {"lookahead_m": 1.0},
    "lookahead 1 m, slack 10 deg": {"lookahead_m": 1.0, "heading_slack": math.radians(10)},
    "lookahead 1.5 m, slack 10 deg": {"lookahead_m": 1.5, "heading_slack": math.radians(10)},
    "lookahead 1 m, slack 20 deg": {"lookahead_m": 1.0, "heading_slack": math.radians(20)},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True)
    parser.add_argument("--split", default="val_seen")
    parser.add_argument("--every", type=int, default=100, help="every K-th episode of the split")
    parser.add_argument("--expert", action="append", default=[], metavar="NAME=JSON")
    args = parser.parse_args()
    settings = dict(SETTINGS)
    for text in args.expert:
        name, _, fields = text.partition("=")
        settings[name] = json.loads(fields)
    for name, fields in settings.items():
        sim = replace(sim_config(width=32), oracle=OracleConfig(**fields))
        env = SignNavEnv(data=args.data, split=args.split, sim=sim)
        agent = make_agent("oracle")
        episodes = env.episode_list[:: args.every]
        changes = steps = 0
        ndtw, success = [], []
        for episode in episodes:
            rollout = run_episode(env, agent, episode.episode_id)
            actions = np.asarray(rollout.actions)
            changes += int((actions[1:] != actions[:-1]).sum())
            steps += len(actions)
            record = episode_record(episode, rollout, 0.0)
            ndtw.append(record["ndtw"])
            success.append(record["success"])
        row = {
            "expert": name,
            "fields": fields,
            "episodes": len(episodes),
            "changes_action": round(changes / max(steps - len(episodes), 1), 3),
            "steps_per_episode": round(steps / len(episodes), 1),
            "ndtw": round(float(np.mean(ndtw)), 3),
            "sr": round(float(np.mean(success)), 3),
        }
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
