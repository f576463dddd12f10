"""How many of a training run's labels are the oracle's tie-break: a left turn where a right one was as good.

Usage: .venv/bin/python benchmarks/oracle_ties.py runs/ship-mirror --data runs/lsi [--episodes 100]

The oracle (``signnav.sim.oracle``) picks, among the headings within its slack of the best, the one needing
the fewest turns, and breaks a tie between as many turns left and right to the left; a half turn is a left
turn. Mirror training (``TrainConfig.mirror``) teaches a stored piece as its mirror image with LEFT and
RIGHT swapped, so a label that was the tie-break becomes a right turn there, while the oracle in that
mirrored building would still have turned left: at those states the mirrored and unmirrored labels disagree.

For ``--episodes`` episodes of each tag of the run's frame store (spread evenly), the poses are replayed
from the episode's start with the executed actions (the run's own ``SimConfig``, noise-free; nothing is
rendered), and at each the oracle's weighing of its 24 headings (:meth:`Oracle.weigh`) tells whether its
label was a tie: its chosen turn count had a mirror twin within the slack (``+k`` and ``-k``), or was the half
turn. One Markdown row per tag: the steps replayed, the share of labels that are ties, of LEFT labels that
are (a tie is broken to the left, so no RIGHT label is one), and of ties that are half turns; and how many
steps the replay gave the stored label (it should be all of them). ``--data`` must be the dataset the store
was collected on (its manifest is checked).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from signnav.env.data import Dataset
from signnav.episodes.format import spread_evenly
from signnav.errors import SignnavError
from signnav.fileio import sha256_file
from signnav.geometry import Action, Pose2
from signnav.sim.agent import step as move
from signnav.sim.oracle import GoalFieldCache, Oracle
from signnav.training.store import FrameStore


def choice(oracle: Oracle, pose: Pose2) -> tuple[int, bool, bool]:
    """The oracle's action code at ``pose`` (as :meth:`Oracle.action`), whether it was a tie between a turn
    left and one right, and whether it was the half turn, from its weighing (:meth:`Oracle.weigh`)."""
    turns, score, slack = oracle.weigh(pose)
    if not np.isfinite(score).any():
        return int(Action.STOP), False, False
    within = turns[score >= score.max() - slack]
    fewest = int(np.abs(within).min())
    chosen = fewest if fewest in within else -fewest  # left (positive) on a tie, as the oracle
    if chosen == 0:
        return int(Action.MOVE_FORWARD), False, False
    half = abs(chosen) * oracle.motion.turn_angle >= math.pi - 1e-9
    tie = half or (fewest in within and -fewest in within)
    return int(Action.TURN_LEFT if chosen > 0 else Action.TURN_RIGHT), tie, half


def tag_rows(store: FrameStore, dataset: Dataset, episodes: int) -> list[dict]:
    sim = store.sim
    by_id = {e.episode_id: e for e in dataset.episodes(store.split)}
    if sha256_file(Path(dataset.root) / "manifest.json") != store.manifest_sha256:
        raise SignnavError(f"{dataset.root} is not the dataset the store's episodes were collected on")
    picked: dict[str, list] = defaultdict(list)
    for index, entry in enumerate(store.entries):
        picked[entry.tag].append((index, entry))
    fields = GoalFieldCache()
    rows = []
    for tag in store.tags:
        chosen = sorted(spread_evenly(picked[tag], episodes), key=lambda item: item[1].scene_id)
        counts = dict.fromkeys(("steps", "agreed", "ties", "half", "left", "left_ties"), 0)
        for index, entry in chosen:
            episode = by_id.get(entry.episode_id)
            if episode is None or episode.scene_id != entry.scene_id:
                raise SignnavError(f"episode {entry.episode_id} of the store is not in {dataset.root}")
            assets = dataset.assets(episode.scene_id, sim)
            goal = np.asarray(episode.goal.position, dtype=np.float64)[:2]
            field = fields.field(assets.scene_id, assets.grid, goal)
            oracle = Oracle(assets.grid, goal, episode.reference_path, sim.oracle, sim.motion, field=field)
            arrays = store.action_arrays(index)
            x, y = float(episode.start_position[0]), float(episode.start_position[1])
            pose = Pose2(x, y, float(episode.start_heading))
            for executed, label in zip(
                arrays["actions"].tolist(), arrays["oracle_actions"].tolist(), strict=True
            ):
                code, tie, half = choice(oracle, pose)
                counts["steps"] += 1
                counts["agreed"] += code == label
                counts["ties"] += tie
                counts["half"] += half
                if code == Action.TURN_LEFT:  # a tie is broken to the left, so no RIGHT label is one
                    counts["left"] += 1
                    counts["left_ties"] += tie
                pose = move(assets.grid, pose, Action(executed), sim.motion).pose
        rows.append({"tag": tag, "episodes": len(chosen), **counts})
    return rows


def _share(row: dict, part: str, whole: str) -> str:
    return f"{row[part] / row[whole]:.3f}" if row[whole] else "-"


def markdown(rows: list[dict]) -> str:
    lines = [
        "| tag | episodes | steps | labels that are ties | LEFT labels that are "
        "| ties that are half turns | replay gave the stored label |",
        "| --- " * 7 + "|",
    ]
    for r in rows:
        shares = [("ties", "steps"), ("left_ties", "left"), ("half", "ties")]
        cells = [str(r["episodes"]), str(r["steps"])] + [_share(r, a, b) for a, b in shares]
        lines.append(f"| {r['tag']} | " + " | ".join([*cells, _share(r, "agreed", "steps")]) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a training run folder (its frames/ store), or a store folder")
    parser.add_argument("--data", required=True, help="the dataset the run was trained on")
    parser.add_argument("--episodes", type=int, default=100, help="episodes per tag, spread evenly")
    args = parser.parse_args()
    try:
        folder = Path(args.run)
        store = FrameStore(folder if (folder / "index.json").is_file() else folder / "frames")
        dataset = Dataset(args.data, max_scenes=2)
        rows = tag_rows(store, dataset, args.episodes)
    except (SignnavError, OSError, ValueError) as error:
        print(f"oracle_ties: {error}", file=sys.stderr)
        return 2
    print(markdown(rows), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
