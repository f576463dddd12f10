"""How often the oracle takes each action on a split: the frequencies the random agent draws from.

.venv/bin/python benchmarks/oracle_action_frequencies.py --data runs/lsi --split train --every 40
"""

from __future__ import annotations

import argparse

import numpy as np

from signnav.agents import make_agent
from signnav.env.signnav_env import SignNavEnv
from signnav.runs.rollout import run_episode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True)
    parser.add_argument("--split", default="train")
    parser.add_argument("--every", type=int, default=40, help="every K-th episode of the split")
    args = parser.parse_args()
    env = SignNavEnv(args.data, split=args.split)
    agent = make_agent("oracle")
    counts = np.zeros(4)
    ids = [e.episode_id for e in env.episode_list][:: args.every]
    for episode_id in ids:
        counts += np.bincount(run_episode(env, agent, episode_id).actions, minlength=4)
    shares = counts / counts.sum()
    names = ("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT")
    print(f"{len(ids)} episodes: " + ", ".join(f"{n} {s:.3f}" for n, s in zip(names, shares, strict=True)))


if __name__ == "__main__":
    main()
