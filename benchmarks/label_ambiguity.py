"""How many of the expert's labels are the only good action, and how many of a model's "wrong" answers are
as good as the expert's: the expert's episodes of a training run, branched at every step.

Usage: .venv/bin/python benchmarks/label_ambiguity.py --run runs/start-k16 --data runs/lsi \
    --checkpoint runs/start-k16/teacher.safetensors --episodes 40 [--tag dagger-3] [--steps 0] [--ndtw 0.02]

For ``--episodes`` of the run's expert episodes (its frame store's ``expert`` tag, spread evenly; ``--tag
dagger-i`` for a DAgger iteration's, the states the policy got itself into), the stored executed actions are
replayed in the simulator (the run's own ``SimConfig``, noise-free) to recover the pose of every
step. At each step, each action STOP, FORWARD, LEFT and RIGHT is tried in place of the expert's, and the
expert then finishes the episode from there (poses only, nothing is rendered). An action is **as good** as the
expert's when the episode so finished succeeds, takes at most ``--steps`` more actions than with the expert's
own action there (none by default: a turn the expert then has to undo costs two) and has an NDTW (1 m, as
``signnav eval``, of the whole path) at most ``--ndtw`` below it. The checkpoint, if given, is run teacher
forced over the same frames, its history window as in training. ``--proxy-slack D`` also checks a cheap
stand-in for the good actions, the expert's action and its second opinion (``Oracle.alternative``) with D
degrees of slack: how often that pair lies within the good actions, and how often it covers them.

Prints one JSON line: the share of the expert's steps with more than one good action (labels that are a
choice, not a fact of the state), the model's accuracy against the expert's action, and its accuracy when any
good action counts as right; the same split by the expert's action. If most of the model's misses are good
actions, what caps its teacher-forced accuracy is the expert's arbitrary choices, not what it sees.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

import numpy as np
import torch

from signnav import metrics
from signnav.env.data import Dataset
from signnav.episodes.format import spread_evenly
from signnav.geometry import Pose2
from signnav.models import StartInputs, load_checkpoint
from signnav.sim.agent import step as move
from signnav.sim.oracle import GoalFieldCache, Oracle
from signnav.sim.simulator import episode_step_limit
from signnav.training.batches import EpisodeBatches, cut_episode
from signnav.training.store import FrameStore

NAMES = ("STOP", "FORWARD", "LEFT", "RIGHT")
STOP = 0


def finish(oracle: Oracle, pose, path: list, first: int, limit: int, steps: int):
    """Take ``first`` at ``pose`` (after ``steps`` actions), then the expert's actions to STOP or ``limit``:
    (stopped, final pose, the path's points, actions in all)."""
    ending = oracle.rollout(pose, max_actions=limit - steps, first=first)
    return ending.stopped, ending.pose, [*path, *ending.positions[1:]], steps + len(ending.actions)


def outcome(episode, stopped: bool, pose, path: list, steps: int) -> tuple[bool, float, int]:
    """(success, NDTW at 1 m, actions) of a finished episode, as ``signnav eval`` scores it."""
    points = metrics.clean_path(np.asarray(path, dtype=np.float64))
    reference = np.asarray(episode.reference_path, dtype=np.float64)[:, :2]
    goal = np.asarray(episode.goal.position, dtype=np.float64)[:2]
    succeeded = metrics.success(stopped, points[-1], goal, float(episode.goal.radius))
    return bool(succeeded), float(metrics.ndtw(points, reference, 1.0)), steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, help="a signnav train --out folder")
    parser.add_argument("--data", required=True, help="the run's dataset folder")
    parser.add_argument("--checkpoint", help="a model to score against the labels (optional)")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--tag", default="expert", help="expert, or dagger-i (the policy's states)")
    parser.add_argument("--steps", type=int, default=0, help="extra actions a good action may cost")
    parser.add_argument("--ndtw", type=float, default=0.02, help="NDTW a good action may cost")
    parser.add_argument(
        "--proxy-slack",
        type=float,
        action="append",
        default=[],
        help="degrees: also score the pair of the expert's action and its second opinion with this slack",
    )
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    store = FrameStore(f"{args.run}/frames")
    sim = store.sim
    dataset = Dataset(args.data, max_scenes=2)
    by_id = {e.episode_id: e for e in dataset.episodes(store.split)}
    model = None
    context = 0
    if args.checkpoint is not None:
        model, _ = load_checkpoint(args.checkpoint)
        model.eval()
        context = model.config.history_length - 1
    loader = EpisodeBatches(store, 1024, 1024, 0, context, coefficient=1.0, epochs=1)
    entries = sorted((e for e in store.entries if e.tag == args.tag), key=lambda e: e.episode_id)
    if not entries:
        raise SystemExit(f"label_ambiguity: no episodes tagged {args.tag!r} (tags: {store.tags})")
    chosen = sorted(spread_evenly(entries, args.episodes), key=lambda e: (e.scene_id, e.episode_id))
    fields = GoalFieldCache()
    proxies: dict[float, list[int]] = {}
    tally = {"steps": 0, "ambiguous": 0, "right": 0, "good": 0, "replayed_as_stored": 0}
    by_label = {name: [0, 0, 0, 0] for name in NAMES}  # steps, ambiguous, right, good
    for entry in chosen:
        episode = by_id[entry.episode_id]
        assets = dataset.assets(episode.scene_id, sim)
        goal = np.asarray(episode.goal.position, dtype=np.float64)[:2]
        field = fields.field(assets.scene_id, assets.grid, goal)
        oracle = Oracle(assets.grid, goal, episode.reference_path, sim.oracle, sim.motion, field=field)
        relaxed = {
            d: Oracle(
                assets.grid,
                goal,
                episode.reference_path,
                replace(sim.oracle, alternative_slack=math.radians(d)),
                sim.motion,
                field=field,
            )
            for d in args.proxy_slack
        }
        limit = episode_step_limit(episode, sim)
        pieces = cut_episode(entry.index, entry.length, max(entry.length, context + 1), context)
        batch = loader.load(pieces)
        keys = ("rgb", "depth", "hint", "hint_box", "hint_visible", "prev_action", "mask")
        labels = batch["actions"][0].tolist()
        predicted = [-1] * len(labels)
        if model is not None:
            with torch.inference_mode():
                predicted = model(StartInputs(**{k: batch[k] for k in keys})).float().argmax(-1)[0].tolist()
        # The poses of the stored episode, replayed from its start.
        x, y = float(episode.start_position[0]), float(episode.start_position[1])
        pose = Pose2(x, y, float(episode.start_heading))
        path = [np.array([pose.x, pose.y])]
        replay_ok = True
        executed = store[entry.index].actions.tolist()  # the expert's own, or (DAgger) the mixture's
        for t, label in enumerate(labels):
            if int(oracle.action(pose)) != label:
                replay_ok = False  # the replay has left the stored episode (not expected without noise)
                break
            results = {a: outcome(episode, *finish(oracle, pose, path, a, limit, t)) for a in range(4)}
            best_ok, best_ndtw, best_steps = results[label]
            good = {
                a
                for a, (ok, ndtw, steps) in results.items()
                if ok and steps <= best_steps + args.steps and ndtw >= best_ndtw - args.ndtw
            } | ({label} if best_ok else set())
            for d, other in relaxed.items():
                proxy = {label, int(other.alternative(pose))}
                counts = proxies.setdefault(d, [0, 0, 0])  # steps, proxy within good, good within proxy
                counts[0] += 1
                counts[1] += proxy <= good
                counts[2] += good <= proxy
            row = by_label[NAMES[label]]
            row[0] += 1
            row[1] += len(good) > 1
            row[2] += predicted[t] == label
            row[3] += predicted[t] == label or predicted[t] in good
            if executed[t] == STOP:
                break
            result = move(assets.grid, pose, executed[t], sim.motion)
            if executed[t] == 1 and np.any(result.pose.position != path[-1]):
                path.append(result.pose.position)
            pose = result.pose
        tally["replayed_as_stored"] += replay_ok
    for row in by_label.values():
        for key, value in zip(("steps", "ambiguous", "right", "good"), row, strict=True):
            tally[key] += value

    def share(a: int, b: int) -> float | None:
        return round(a / b, 3) if b else None

    def scores(right: int, good: int, n: int) -> dict:
        if model is None:
            return {}
        return {"accuracy": share(right, n), "accuracy_any_good_action": share(good, n)}

    print(
        json.dumps(
            {
                "run": args.run,
                "checkpoint": args.checkpoint,
                "tag": args.tag,
                "episodes": len(chosen),
                "replayed_as_stored": tally["replayed_as_stored"],
                "steps": tally["steps"],
                "tolerance": {"steps": args.steps, "ndtw": args.ndtw},
                "more_than_one_good_action": share(tally["ambiguous"], tally["steps"]),
                **scores(tally["right"], tally["good"], tally["steps"]),
                "proxies": {
                    f"slack {d:g} deg": {"within_good": share(a, n), "covers_good": share(b, n)}
                    for d, (n, a, b) in proxies.items()
                },
                "by_expert_action": {
                    name: {
                        "steps": n,
                        "more_than_one_good_action": share(amb, n),
                        **scores(right, good, n),
                    }
                    for name, (n, amb, right, good) in by_label.items()
                },
            }
        )
    )


if __name__ == "__main__":
    main()
