"""What a training run's frame store holds, per collection: episode lengths and the actions taken and asked.

Usage: .venv/bin/python benchmarks/store_actions.py runs/start-small [--every 10]

For each tag of the run's frame store (RUN/frames, or a store folder itself): ``expert`` (teacher forcing's
episodes) and ``dagger-1`` ... (the episodes each DAgger iteration collected), in the order they were added,
one Markdown row: episodes, frames, the median and 90th percentile of their lengths, the share that reached
the store's step limit (its SimConfig's ``max_steps``), the shares of the oracle's labels (STOP, FORWARD,
LEFT, RIGHT) and of the executed actions, how often the executed action was not the oracle's, and the share
of episodes in which the oracle ever asked to stop. It reads only the action arrays (``--every K``: every
K-th episode of each tag, for a quick look at a large store), so it takes seconds to minutes, not the
frames' hours.

A DAgger iteration whose episodes run to the step limit, with labels that are nearly all turns, is
collecting a policy that spins in place: its frames then outnumber the expert's in the aggregate.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from signnav.errors import SignnavError
from signnav.geometry import Action
from signnav.training.store import FrameStore

NAMES = ("STOP", "FWD", "LEFT", "RIGHT")


def tag_rows(store: FrameStore, every: int = 1) -> list[dict]:
    """One dict per tag of ``store``: counts over every ``every``-th of its episodes."""
    picked: dict[str, list[int]] = defaultdict(list)
    for index, entry in enumerate(store.entries):
        picked[entry.tag].append(index)
    rows = []
    for tag in store.tags:
        indices = picked[tag][::every]
        lengths = np.array([store.entries[i].length for i in indices])
        oracle, executed = np.zeros(len(Action)), np.zeros(len(Action))
        differ = asked_stop = 0
        for i in indices:
            arrays = store.action_arrays(i)
            oracle += np.bincount(arrays["oracle_actions"], minlength=len(Action))
            executed += np.bincount(arrays["actions"], minlength=len(Action))
            differ += int(np.sum(arrays["actions"] != arrays["oracle_actions"]))
            asked_stop += bool(np.any(arrays["oracle_actions"] == Action.STOP))
        frames = int(lengths.sum())
        rows.append(
            {
                "tag": tag,
                "episodes": len(indices),
                "frames": frames,
                "median_length": float(np.median(lengths)),
                "p90_length": float(np.percentile(lengths, 90)),
                "at_step_limit": float(np.mean(lengths >= store.sim.max_steps)),
                "oracle": (oracle / frames).tolist(),
                "executed": (executed / frames).tolist(),
                "not_the_oracles": differ / frames,
                "oracle_asked_stop": asked_stop / len(indices),
            }
        )
    return rows


def _shares(values: list[float]) -> str:
    return " / ".join(f"{v:.3f}" for v in values)


def markdown(rows: list[dict], max_steps: int) -> str:
    header = (
        f"| tag | episodes | frames | length median / p90 | at {max_steps} steps | oracle {'/'.join(NAMES)} "
        f"| executed {'/'.join(NAMES)} | executed not the oracle's | oracle asked to stop |"
    )
    lines = [header, "| --- " * 9 + "|"]
    for r in rows:
        lines.append(
            f"| {r['tag']} | {r['episodes']} | {r['frames']} "
            f"| {r['median_length']:.0f} / {r['p90_length']:.0f} "
            f"| {r['at_step_limit']:.3f} | {_shares(r['oracle'])} | {_shares(r['executed'])} "
            f"| {r['not_the_oracles']:.3f} | {r['oracle_asked_stop']:.3f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a training run's folder (its frames/), or a frame store's")
    parser.add_argument("--every", type=int, default=1, help="every K-th episode of each tag (default 1)")
    args = parser.parse_args(argv)
    if args.every < 1:
        parser.error(f"--every must be >= 1, got {args.every}")
    folder = args.run / "frames" if (args.run / "frames" / "index.json").is_file() else args.run
    try:
        store = FrameStore(folder)
    except SignnavError as error:
        print(f"store_actions: {error}", file=sys.stderr)
        return 2
    if not len(store):
        print(f"store_actions: {folder} holds no episodes", file=sys.stderr)
        return 2
    print(markdown(tag_rows(store, args.every), store.sim.max_steps))
    return 0


if __name__ == "__main__":
    sys.exit(main())
