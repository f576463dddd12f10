"""Where a START checkpoint goes wrong in its own episodes: it drives (DAgger's beta = 0) and the oracle's
action is recorded at every state it visits, as DAgger's collection does.

Usage: .venv/bin/python benchmarks/closed_loop_failures.py \
    --checkpoint src/signnav/checkpoints/start-small.safetensors --data runs/lsi \
    --split val_seen --episodes 100 --workers 2

Prints one JSON line:

- ``confusion``: steps counted by the oracle's action (rows) and the policy's (columns), STOP, FORWARD,
  LEFT, RIGHT. Rows far from the diagonal are what the policy does instead of what the expert would do from
  the same state; the rows' totals say what kind of states the policy spends its steps in (an expert that
  mostly wants to turn means the policy is facing the wrong way).
- ``blocked_forward``: the share of the policy's forward steps after which the depth frame did not change
  (it drove into something and did not move).
- ``ends``: right STOPs, STOPs where the oracle would not stop (with a hint in view or not), and episodes that
  ran to the step limit.
- ``wrong_stop_hint``: at each wrong STOP with a hint in view, the arrow the rule agent's glyph reader sees in
  it; ``steps_since_hint_at_wrong_stop``: how long before a wrong STOP a hint was last in view.

Episodes are spread evenly over the split; the same arguments give the same figures.
"""

from __future__ import annotations

import argparse
import collections
import json

import numpy as np

from signnav.agents.rule.arrows import read_arrow
from signnav.env.config import sim_config
from signnav.env.data import Dataset
from signnav.episodes.format import spread_evenly
from signnav.models import load_checkpoint
from signnav.training.data import iter_sequences
from signnav.training.train import CheckpointPolicy

ACTIONS = ("STOP", "FORWARD", "LEFT", "RIGHT")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--data", required=True, help="a signnav dataset folder")
    parser.add_argument("--split", default="val_seen")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model, _ = load_checkpoint(args.checkpoint)
    config = model.config
    sim = sim_config(width=config.image_width, height=config.image_height, crop_size=config.hint_size)
    episodes = list(Dataset(args.data, max_scenes=1).episodes(args.split))
    ids = [e.episode_id for e in spread_evenly(episodes, args.episodes)]
    count = len(ids)
    sequences = iter_sequences(
        args.data,
        args.split,
        ids,
        sim,
        workers=args.workers,
        seed=args.seed,
        beta=0.0,
        policy_factory=CheckpointPolicy(args.checkpoint),
    )
    confusion = np.zeros((4, 4), np.int64)
    ends: collections.Counter[str] = collections.Counter()
    wrong_hint: collections.Counter[str] = collections.Counter()
    since: list[int] = []
    forward = blocked = 0
    for s in sequences:
        oracle, taken = s.oracle_actions.astype(np.int64), s.actions.astype(np.int64)
        confusion += np.bincount(oracle * 4 + taken, minlength=16).reshape(4, 4)
        depth = s.depth.astype(np.float32).reshape(len(s), -1)
        unchanged = np.abs(depth[1:] - depth[:-1]).max(axis=1) < 1e-3
        moved_forward = taken[:-1] == 1
        forward += int(moved_forward.sum())
        blocked += int((moved_forward & unchanged).sum())
        last = len(s) - 1
        if taken[last] != 0:
            ends["step limit"] += 1
            continue
        if oracle[last] == 0:
            ends["right STOP"] += 1
            continue
        in_view = bool(s.hint_visible[last])
        ends["wrong STOP, hint in view" if in_view else "wrong STOP, no hint in view"] += 1
        if in_view:
            wrong_hint[str(read_arrow(s.hint[last])[0])] += 1
        seen = np.nonzero(s.hint_visible[: last + 1])[0]
        if len(seen):
            since.append(int(last - seen[-1]))
    row = {
        "checkpoint": args.checkpoint,
        "split": args.split,
        "episodes": count,
        "confusion": {
            name: dict(zip(ACTIONS, map(int, confusion[i]), strict=True)) for i, name in enumerate(ACTIONS)
        },
        "blocked_forward": round(blocked / max(forward, 1), 3),
        "forward_steps": forward,
        "ends": dict(ends),
        "wrong_stop_hint": dict(wrong_hint),
        "steps_since_hint_at_wrong_stop": sorted(since),
    }
    print(json.dumps(row))


if __name__ == "__main__":
    main()
