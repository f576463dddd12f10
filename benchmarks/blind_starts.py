"""Which episodes start blind, and how agents do in them: SR by whether a sign is in view from the start.

Usage: .venv/bin/python benchmarks/blind_starts.py --eval runs/eval/A/val_seen/start \
    [--eval runs/eval/B/val_seen/rule ...] [--width 96]

An episode starts *blind* when no hint comes into view from the start position within a full turn in place
(the first frame and 24 left turns of 15 degrees, as the START agent's ``look_for_sign`` turns): there
nothing the agent sees says which way to go, and only exploring finds a sign. For the episodes every
``signnav eval`` folder ran (their ``episodes.jsonl``), this replays each start as the first folder's
evaluation rendered it (its ``config.json``: data, split, seed, renderer, noise, hint crop, arrival marks;
the image side ``--width``, by default the first folder's that is set, else 128) and prints one JSON line:
by building type (the scene id's prefix) and over all, the blind and sighted starts, each with its number
of episodes and each folder's successes. The folders must come from one dataset, split and seed, and the
same sensor settings. It renders only the starts: 400 episodes in about a minute.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path
from typing import Any

from signnav.agents.start import FULL_TURN
from signnav.env.config import EnvConfig, sim_config
from signnav.env.signnav_env import SignNavEnv
from signnav.errors import SignnavError
from signnav.evaluation.runfolder import read_records
from signnav.geometry import Action
from signnav.runs.rollout import episode_seed

# What must agree between the folders for one replay to stand for them all (the image side may differ:
# each agent sees its own, and --width picks the one replayed).
SAME = ("data", "split", "seed", "renderer", "noise", "crop_from", "arrival_hint")
DEFAULT_WIDTH = 128


def sees_a_sign(env: SignNavEnv, episode_id: int, seed: int) -> bool:
    """Whether a hint is in view at the start of ``episode_id`` or after one of a full turn's left turns."""
    episode = env.episode_list[env.index_of(episode_id)]
    observation, _ = env.reset(seed=episode_seed(seed, episode), options={"episode_id": int(episode_id)})
    for _ in range(FULL_TURN):
        if int(observation["hint_visible"]):
            return True
        observation, *_ = env.step(int(Action.TURN_LEFT))
    return bool(int(observation["hint_visible"]))


def read_folder(folder: Path) -> tuple[dict[str, Any], dict[int, dict[str, Any]]]:
    """A folder's ``config.json`` and its records by episode id."""
    rows = read_records(folder)
    try:
        config = json.loads((folder / "config.json").read_text())
    except (OSError, ValueError) as error:
        raise SignnavError(f"{folder}: no readable config.json ({error})") from None
    if not isinstance(config, dict) or any(name not in config for name in SAME):
        raise SignnavError(f"{folder}: config.json is not a signnav eval config")
    return config, {int(r["episode_id"]): r for r in rows}


def tabulate(args: argparse.Namespace) -> dict[str, Any]:
    folders = [Path(f) for f in args.eval]
    if len({f.resolve() for f in folders}) < len(folders):
        raise SignnavError("a folder is given twice")
    read = [read_folder(folder) for folder in folders]
    first = read[0][0]
    for folder, (config, _) in zip(folders[1:], read[1:], strict=True):
        differ = [name for name in SAME if config[name] != first[name]]
        if differ:
            raise SignnavError(f"{folder} differs from {folders[0]} in {', '.join(differ)}")
    if args.width is not None and args.width < 8:
        raise SignnavError(f"--width must be at least 8 pixels, got {args.width}")
    width = args.width or next((c["width"] for c, _ in read if c.get("width")), None) or DEFAULT_WIDTH
    names = [f.name for f in folders] if len({f.name for f in folders}) == len(folders) else map(str, folders)
    records = dict(zip(names, (rows for _, rows in read), strict=True))
    common = sorted(set.intersection(*(set(rows) for rows in records.values())))
    if not common:
        raise SignnavError("the folders have no episode in common")
    sim = sim_config(
        width=width,
        renderer=first["renderer"],
        noise=first["noise"],
        crop_from=first["crop_from"],
        arrival_hint=first["arrival_hint"],
    )
    env = SignNavEnv(EnvConfig(first["data"], first["split"], max_scenes=2, sim=sim))
    rows_of = next(iter(records.values()))
    table: dict[str, dict[str, Any]] = collections.defaultdict(
        lambda: {"episodes": 0, "successes": collections.Counter()}
    )
    for episode_id in common:
        kind = rows_of[episode_id]["scene_id"].split("-")[0]
        start = "sighted" if sees_a_sign(env, episode_id, int(first["seed"])) else "blind"
        for group in (kind, "all"):
            cell = table[f"{group} {start}"]
            cell["episodes"] += 1
            for name, rows in records.items():
                cell["successes"][name] += int(bool(rows[episode_id]["success"]))
    starts = {key: {"episodes": c["episodes"], "successes": dict(c["successes"])} for key, c in table.items()}
    return {
        "split": first["split"],
        "width": width,
        "episodes": len(common),
        "starts": dict(sorted(starts.items())),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eval", action="append", required=True, help="a signnav eval folder (repeatable)")
    parser.add_argument("--width", type=int, default=None, help="image side replayed (default: see above)")
    args = parser.parse_args(argv)
    try:
        out = tabulate(args)
    except SignnavError as error:
        print(f"blind_starts: {error}", file=sys.stderr)
        return 2
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
