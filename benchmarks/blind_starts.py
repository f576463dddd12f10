"""Which episodes start blind, and how agents do in them: SR by whether a sign is in view from the start.

Usage: .venv/bin/python benchmarks/blind_starts.py --data runs/lsi --split val_seen \
    --eval runs/eval/A/val_seen/start [--eval runs/eval/B/val_seen/rule ...] [--width 96]

An episode starts *blind* when no hint comes into view from the start position within a full turn in place
(24 turns of 15 degrees to the left, as the START agent's ``look_for_sign`` turns): there nothing the agent
sees says which way to go, and only exploring finds a sign. For the episodes every ``signnav eval`` folder
ran (their ``episodes.jsonl``), this replays each start (``env.reset`` with the evaluation's episode seed,
then up to 24 left turns at ``--width``, default the first folder's image width that is set, else 128) and
prints one JSON line: by building type (the scene id's prefix) and over all, the number of blind and
sighted starts and each folder's successes in each. It renders only the starts: 400 episodes in about a
minute.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path

from signnav.env.config import EnvConfig, sim_config
from signnav.env.signnav_env import SignNavEnv
from signnav.errors import SignnavError
from signnav.evaluation.runfolder import read_records
from signnav.geometry import Action
from signnav.runs.rollout import episode_seed

FULL_TURN = 24


def sees_a_sign(env: SignNavEnv, episode_id: int, seed: int) -> bool:
    """Whether a hint is in view at the start of ``episode_id`` or after one of 24 left turns there."""
    episode = env.episode_list[env.index_of(episode_id)]
    observation, _ = env.reset(seed=episode_seed(seed, episode), options={"episode_id": int(episode_id)})
    for _ in range(FULL_TURN):
        if int(observation["hint_visible"]):
            return True
        observation, *_ = env.step(int(Action.TURN_LEFT))
    return bool(int(observation["hint_visible"]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="the dataset the evaluations ran on")
    parser.add_argument("--split", required=True)
    parser.add_argument("--eval", action="append", required=True, type=Path, help="a signnav eval folder")
    parser.add_argument(
        "--width",
        type=int,
        default=None,
        help="image side (default: the first folder's that is set, else 128)",
    )
    args = parser.parse_args(argv)
    records: dict[str, dict[int, dict]] = {}
    seed, width = 0, args.width
    for folder in args.eval:
        try:
            rows = read_records(folder)
            config = json.loads((folder / "config.json").read_text())
        except (SignnavError, OSError, ValueError) as error:
            print(f"blind_starts: {folder}: {error}", file=sys.stderr)
            return 2
        if config.get("split") != args.split:
            print(f"blind_starts: {folder} is a {config.get('split')} run, not {args.split}", file=sys.stderr)
            return 2
        seed = int(config.get("seed", 0))
        width = width or config.get("width")
        if str(folder) in records:
            print(f"blind_starts: {folder} is given twice", file=sys.stderr)
            return 2
        records[str(folder)] = {int(r["episode_id"]): r for r in rows}
    names = [folder.name for folder in args.eval]
    if len(set(names)) == len(names):  # short names where they tell the folders apart
        records = {name: rows for name, rows in zip(names, records.values(), strict=True)}
    first = next(iter(records.values()))
    common = sorted(set.intersection(*(set(r) for r in records.values())))
    if not common:
        print("blind_starts: the folders have no episode in common", file=sys.stderr)
        return 2
    env = SignNavEnv(EnvConfig(args.data, args.split, max_scenes=2, sim=sim_config(width=width or 128)))
    table: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for episode_id in common:
        kind = first[episode_id]["scene_id"].split("-")[0]
        start = "sighted" if sees_a_sign(env, episode_id, seed) else "blind"
        for group in (kind, "all"):
            table[f"{group} {start}"]["episodes"] += 1
            for name, rows in records.items():
                table[f"{group} {start}"][name] += int(bool(rows[episode_id]["success"]))
    out = {"split": args.split, "width": width, "episodes": len(common)}
    out["starts"] = {key: dict(counts) for key, counts in sorted(table.items())}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
