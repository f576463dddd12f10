"""Score START checkpoints as ``signnav train`` scores its policy: greedy, on val_seen episodes spread over
the split, with or without the wall reflex, so that a checkpoint made elsewhere (the shipped file, an
average of a run's policies) can be set beside a run's ``history.jsonl``.

Usage: .venv/bin/python benchmarks/score_checkpoints.py --data runs/lsi --episodes 200 --unstick \
    shipped=src/signnav/checkpoints/start-small.safetensors mem3=runs/start-mem/policy-dagger-3.safetensors

One JSON line per checkpoint: its SR, SPL and mean distance left (m), the episodes and the seconds taken.
The episodes are ``signnav.training.selection.score_policy``'s (the run's own), rendered at each model's
sizes; the same figures come from ``signnav eval --agent start --agent-set look_for_sign=false --agent-set
explore=false --agent-set look_again=null --agent-set hand_over=null [--agent-set unstick=false] --split
val_seen --episodes N``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", metavar="NAME=PATH", help="START checkpoints to score")
    parser.add_argument("--data", type=Path, required=True, help="a dataset folder")
    parser.add_argument("--split", default="val_seen")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--unstick", action="store_true", help="with the wall reflex, as unstick=true runs")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    from signnav.env.config import sim_config
    from signnav.errors import SignnavError
    from signnav.models import load_checkpoint
    from signnav.training.selection import score_policy

    named = [item.partition("=") for item in args.checkpoints]
    if any(not name or not sep or not path for name, sep, path in named):
        print("score_checkpoints: give each checkpoint as NAME=PATH", file=sys.stderr)
        return 2
    for name, _, path in named:
        try:
            model, _ = load_checkpoint(path)
        except SignnavError as error:
            print(f"score_checkpoints: {error}", file=sys.stderr)
            return 2
        c = model.config
        sim = sim_config(width=c.image_width, height=c.image_height, crop_size=c.hint_size)
        started = time.perf_counter()
        scores = score_policy(
            model,
            str(args.data),
            args.split,
            args.episodes,
            sim,
            args.seed,
            args.workers,
            unstick=args.unstick,
        )
        row = {"name": name, "checkpoint": path, "split": args.split, "unstick": args.unstick, **scores}
        print(json.dumps({**row, "seconds": round(time.perf_counter() - started, 1)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
