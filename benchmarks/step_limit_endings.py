"""How the episodes of a `signnav eval` run that reached the step limit spent their last steps.

Usage: .venv/bin/python benchmarks/step_limit_endings.py --eval runs/eval/FOLDER [--limit 40] \
    [--agent-set look_for_sign=false --agent-set unstick=false --agent-set explore=false \
     --agent-set look_again=null --agent-set hand_over=null]

Runs the same agent (the folder's ``config.json``: agent, checkpoint, options, or those given here) again
through the first ``--limit`` of the folder's episodes that ended at the step limit, in one process, and
sorts each by its last ``--tail`` steps:

- ``held at a wall``: the agent stayed within ``--still-m`` of one place, and some of its forward steps there
  did not move it (it drove into something, turned, drove into it again);
- ``turning in place``: it stayed in place without stepping forward (turns back and forth);
- ``wandering``: it moved about further than that (lost, not stuck).

Prints one JSON line: the counts, and per episode its id, scene, class, actions in the tail and how far the
tail spread (m). The episodes are run as `signnav eval` runs them (the same seed), so an agent without
randomness retraces its evaluated episodes.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
from pathlib import Path

import numpy as np

from signnav.cli.runs import agent_options
from signnav.errors import SignnavError
from signnav.evaluation.evaluate import evaluation_env, make_evaluated_agent
from signnav.evaluation.runfolder import read_config, read_records
from signnav.runs.parallel import one_thread_here
from signnav.runs.rollout import run_episode


def ending(positions: np.ndarray, actions: list[int], tail: int, still_m: float) -> tuple[str, dict]:
    """The class of an episode's last ``tail`` steps, and what it was decided on."""
    where = positions[-tail - 1 :, :2]
    acts = np.asarray(actions[-tail:])
    spread = float(np.ptp(where, axis=0).max())
    moved = np.linalg.norm(np.diff(where, axis=0), axis=1)
    held = int(((acts == 1) & (moved < 0.05)).sum())
    counts = {name: int((acts == a).sum()) for a, name in enumerate(("stop", "forward", "left", "right"))}
    facts = {"spread_m": round(spread, 2), "held_forward": held, **counts}
    if spread >= still_m:
        return "wandering", facts
    return ("held at a wall" if held else "turning in place"), facts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eval", type=Path, required=True, help="a signnav eval output folder")
    parser.add_argument("--limit", type=int, default=40)
    parser.add_argument("--tail", type=int, default=200)
    parser.add_argument("--still-m", type=float, default=1.5)
    parser.add_argument("--agent-set", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    try:
        records = read_records(args.eval)
        config = read_config(args.eval)
        options = {**config.agent_options, **agent_options(args.agent_set)}
        agent = make_evaluated_agent(dataclasses.replace(config, agent_options=options))
    except SignnavError as error:
        raise SystemExit(str(error)) from None
    chosen = [r for r in records if r["end"] == "max_steps"][: args.limit]
    env = evaluation_env(config)
    counts: collections.Counter[str] = collections.Counter()
    rows = []
    with one_thread_here():
        for record in chosen:
            rollout = run_episode(env, agent, record["episode_id"], seed=config.seed)
            kind, facts = ending(rollout.positions, rollout.actions, args.tail, args.still_m)
            counts[kind] += 1
            rows.append(
                {
                    "episode_id": record["episode_id"],
                    "scene_id": record["scene_id"],
                    "end": rollout.end,
                    "class": kind,
                    **facts,
                }
            )
    print(
        json.dumps(
            {
                "eval": str(args.eval),
                "options": options,
                "episodes": len(rows),
                "counts": dict(counts),
                "rows": rows,
            }
        )
    )


if __name__ == "__main__":
    main()
