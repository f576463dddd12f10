"""Measure the rule-based agent over N episodes of a split, with K processes, as JSON: its scores and its
speed.

Usage: python benchmarks/rule_agent_sr.py --data runs/lsi --split val_seen --episodes 200 --workers 2 \
    [--set explore_rescan_m=6 --set wall_goal_range_m=[1.2,3.9]]
The N episodes are the ones ``signnav eval --episodes N`` picks (spread evenly over the split, so that every
scene of it is in them), and the scores are computed by the same functions, so that the two agree; ``--set``
overrides a field of :class:`~signnav.agents.rule.RuleAgentConfig` (the value is read as JSON), which is how
the constants were measured against each other. Prints one JSON object: SR, NDTW and SDTW at 1 m and 3 m, SPL,
how episodes ended, the agent's own time per step and the steps per second of agent and simulator together;
``--out FILE`` also writes one line per episode (JSON lines, without the paths).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter
from typing import Any

from signnav.agents import make_agent
from signnav.env.signnav_env import SignNavEnv
from signnav.episodes.format import spread_evenly
from signnav.evaluation.records import episode_record, summarize
from signnav.runs.parallel import map_chunks, scene_chunks
from signnav.runs.rollout import run_episode

SCORES = (
    "sr",
    "ndtw",
    "sdtw",
    "ndtw_3m",
    "sdtw_3m",
    "spl",
    "oracle_sr",
    "path_length_m",
    "ended_by_max_steps",
)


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


def _run(job: tuple[str, str, list[int], int, dict[str, Any]]) -> list[dict]:
    data, split, episode_ids, max_steps, overrides = job
    env = SignNavEnv(data, split=split, max_steps=max_steps)
    agent = _TimedAgent(make_agent("rule", **overrides))
    results = []
    for episode_id in episode_ids:
        agent.seconds, agent.steps = 0.0, 0
        started = time.perf_counter()
        rollout = run_episode(env, agent, episode_id)
        seconds = time.perf_counter() - started
        record = episode_record(env.episode_list[env.index_of(episode_id)], rollout, seconds)
        del record["path"]
        record["agent_seconds"] = agent.seconds
        record["min_distance_to_goal"] = round(rollout.min_distance_to_goal, 3)
        results.append(record)
    return results


def _override(text: str) -> tuple[str, Any]:
    name, _, value = text.partition("=")
    if not name or not value:
        raise argparse.ArgumentTypeError(f"--set takes NAME=VALUE, got {text!r}")
    parsed = json.loads(value)
    return name, tuple(parsed) if isinstance(parsed, list) else parsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="runs/lsi")
    parser.add_argument("--split", default="val_seen")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-steps", type=int, default=500)
    parser.add_argument("--set", type=_override, action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--out", default=None, help="write one JSON line per episode here")
    args = parser.parse_args()
    overrides = dict(args.set)
    make_agent("rule", **overrides)  # a misspelt field fails here, not in a worker
    episodes = SignNavEnv(args.data, split=args.split).episode_list
    episodes = spread_evenly(episodes, args.episodes)  # as signnav eval --episodes picks them
    jobs = [(args.data, args.split, ids, args.max_steps, overrides) for ids in scene_chunks(episodes)]
    started = time.perf_counter()
    results = sorted(map_chunks(_run, jobs, workers=args.workers), key=lambda r: r["episode_id"])
    wall = time.perf_counter() - started
    if args.out:
        with open(args.out, "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in results)
    steps = sum(r["steps"] for r in results)
    agent_seconds = sum(r["agent_seconds"] for r in results)
    summary = summarize(results)
    failures = Counter(
        "stopped away" if r["end"] == "stop" else "out of steps" for r in results if not r["success"]
    )
    print(
        json.dumps(
            {
                "data": args.data,
                "split": args.split,
                "episodes": len(results),
                "overrides": overrides,
                **{key: summary[key] for key in SCORES},
                "sr_by_scene": {k: v["sr"] for k, v in summary["by_scene"].items()},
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
