"""Measure the rule-based agent's success rate over N episodes of a split, with K processes, as JSON.

Usage: python benchmarks/rule_agent_sr.py --data runs/lsi --split val_unseen --episodes 200 --workers 2
The N episodes are spread evenly over the split (every len/N-th), so that every scene of it is in them.
Prints one JSON object: SR, how episodes ended, the agent's own time per step and the steps per second of
agent and simulator together; ``--out FILE`` also writes one line per episode (JSON lines).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from collections import Counter

import numpy as np

from signnav.agents import make_agent
from signnav.env.signnav_env import SignNavEnv
from signnav.runs.rollout import run_episode


class _TimedAgent:
    """Wraps an agent to add up the time spent in its ``act``."""

    def __init__(self, agent) -> None:
        self.agent, self.privileged, self.seconds, self.steps = agent, agent.privileged, 0.0, 0

    def reset(self, destination: str, seed: int | None = None) -> None:
        self.agent.reset(destination, seed)

    def act(self, observation) -> int:
        started = time.perf_counter()
        action = self.agent.act(observation)
        self.seconds += time.perf_counter() - started
        self.steps += 1
        return action


def _run(job: tuple[str, str, list[int], int]) -> list[dict]:
    data, split, episode_ids, max_steps = job
    env = SignNavEnv(data, split=split, max_steps=max_steps)
    agent = _TimedAgent(make_agent("rule"))
    results = []
    for episode_id in episode_ids:
        agent.seconds, agent.steps = 0.0, 0
        started = time.perf_counter()
        rollout = run_episode(env, agent, episode_id)
        results.append(
            {
                "episode_id": rollout.episode_id,
                "scene_id": rollout.scene_id,
                "success": rollout.success,
                "end": rollout.end,
                "steps": len(rollout.actions),
                "distance_to_goal": round(rollout.distance_to_goal, 3),
                "min_distance_to_goal": round(rollout.min_distance_to_goal, 3),
                "agent_seconds": agent.seconds,
                "seconds": time.perf_counter() - started,
            }
        )
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="runs/lsi")
    parser.add_argument("--split", default="val_unseen")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-steps", type=int, default=500)
    parser.add_argument("--out", default=None, help="write one JSON line per episode here")
    args = parser.parse_args()
    ids = [e.episode_id for e in SignNavEnv(args.data, split=args.split).episode_list]
    picked = [ids[i] for i in np.linspace(0, len(ids) - 1, min(args.episodes, len(ids))).round().astype(int)]
    jobs = [(args.data, args.split, picked[k :: args.workers], args.max_steps) for k in range(args.workers)]
    started = time.perf_counter()
    if args.workers == 1:
        parts = [_run(jobs[0])]
    else:
        with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
            parts = pool.map(_run, jobs)
    wall = time.perf_counter() - started
    results = sorted((r for part in parts for r in part), key=lambda r: r["episode_id"])
    if args.out:
        with open(args.out, "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in results)
    steps = sum(r["steps"] for r in results)
    agent_seconds = sum(r["agent_seconds"] for r in results)
    by_scene: dict[str, list[bool]] = {}
    for r in results:
        by_scene.setdefault(r["scene_id"], []).append(r["success"])
    failures = Counter(
        "stopped away" if r["end"] == "stop" else "out of steps" for r in results if not r["success"]
    )
    print(
        json.dumps(
            {
                "data": args.data,
                "split": args.split,
                "episodes": len(results),
                "sr": round(float(np.mean([r["success"] for r in results])), 4),
                "sr_by_scene": {k: round(float(np.mean(v)), 3) for k, v in sorted(by_scene.items())},
                "failures": dict(failures),
                "mean_steps": round(steps / len(results), 1),
                "agent_ms_per_step": round(1e3 * agent_seconds / steps, 3),
                "agent_steps_per_s": round(steps / agent_seconds),
                "env_and_agent_steps_per_s_per_process": round(steps / sum(r["seconds"] for r in results)),
                "workers": args.workers,
                "cpus": os.cpu_count(),
                "wall_s": round(wall, 1),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
