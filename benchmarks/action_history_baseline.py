"""How much of the expert's next action its own last actions give away: a blind predictor (no images), and
how a START checkpoint does where that predictor is right and where it is wrong.

Usage: .venv/bin/python benchmarks/action_history_baseline.py --run runs/start-k16 --episodes 3000 \
    [--tag dagger-3] [--checkpoint C --model-episodes 60]

The blind predictor is a lookup table: for each run of the expert's last j actions (``START`` before an
episode's first step), the action the expert most often took next. It is fitted on the first 80 % of
``--episodes`` of the run's frame store (tag ``expert``, in a seeded random order) and scored on the other
20 %, for each j of ``--context``. A high score means a model fed its previous actions can pick the expert's
next action without looking: it may learn the expert's rhythm in place of what the view shows (the copycat
problem of imitation with action history), and in closed loop repeat its own mistakes.

With ``--tag`` (a DAgger iteration's episodes, the policy's states), the table fitted on the expert's
episodes is also scored there, with the actions executed before each step (the policy's or the expert's, as
the model is fed them in training) as the context and the expert's action as the answer: how far the
expert's rhythm still holds in the states DAgger adds.

With ``--checkpoint``, ``--model-episodes`` of the held-out episodes (spread evenly) are run through the model
teacher forced (the stored frames and the expert's previous actions, the model's own history window, as in
training), and the model's accuracy against the expert is given where the blind predictor (with the model's
own window, k - 1 actions, at most the longest ``--context``) is right and where it is wrong, with how often
the model picks what the blind predictor picks.
"""

from __future__ import annotations

import argparse
import collections
import json

import numpy as np

START = 4  # the "previous action" before an episode's first step


def contexts(actions: np.ndarray, j: int) -> list[tuple[int, ...]]:
    """The expert's j actions before each step of one episode (START-padded), oldest first."""
    padded = [START] * j + [int(a) for a in actions]
    return [tuple(padded[t : t + j]) for t in range(len(actions))]


def fit(episodes: list[np.ndarray], j: int) -> dict[tuple[int, ...], int]:
    """The lookup table: for each context of j actions, the expert's most frequent next action."""
    counts: dict[tuple[int, ...], collections.Counter] = collections.defaultdict(collections.Counter)
    for actions in episodes:
        for key, action in zip(contexts(actions, j), actions, strict=True):
            counts[key][int(action)] += 1
    return {key: c.most_common(1)[0][0] for key, c in counts.items()}


def predict(table: dict[tuple[int, ...], int], actions: np.ndarray, j: int) -> np.ndarray:
    """The table's prediction at each step (FORWARD for a context it never saw), from the actions taken
    before each step being ``actions`` (the expert's own, in its episodes)."""
    return np.array([table.get(key, 1) for key in contexts(actions, j)], dtype=np.int64)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, help="a signnav train --out folder (its frames/ store)")
    parser.add_argument("--episodes", type=int, default=3000, help="expert episodes to fit and score on")
    parser.add_argument("--context", default="1,2,4,8,15", help="comma-separated numbers of past actions")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tag", action="append", default=[], help="also score on this tag's episodes")
    parser.add_argument("--checkpoint", default=None, help="also score this START checkpoint")
    parser.add_argument("--model-episodes", type=int, default=60, help="held-out episodes for the model")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    from signnav.training.store import FrameStore

    store = FrameStore(f"{args.run}/frames")
    entries = [e for e in store.entries if e.tag == "expert"]
    if not entries:
        raise SystemExit(f"action_history_baseline: {args.run}/frames has no expert episodes")
    order = np.random.default_rng(args.seed).permutation(len(entries))[: args.episodes]
    chosen = [entries[i] for i in order]
    cut = max(1, int(0.8 * len(chosen)))
    fitted, held = chosen[:cut], chosen[cut:]
    if not held:
        raise SystemExit("action_history_baseline: give --episodes of at least 2")
    fit_actions = [store.oracle_actions(e.index) for e in fitted]
    held_actions = [store.oracle_actions(e.index) for e in held]
    steps = sum(len(a) for a in held_actions)
    blind = {}
    for j in sorted({int(x) for x in args.context.split(",")}):
        table = fit(fit_actions, j)
        right = sum(int((predict(table, a, j) == a).sum()) for a in held_actions)
        blind[str(j)] = round(right / steps, 3)
    majority = collections.Counter(int(x) for a in fit_actions for x in a).most_common(1)[0][0]
    always = sum(int((a == majority).sum()) for a in held_actions) / steps
    report = {
        "run": args.run,
        "fitted_episodes": len(fitted),
        "held_out_episodes": len(held),
        "held_out_steps": steps,
        "always_the_most_frequent_action": round(always, 3),
        "blind_accuracy_by_context": blind,
    }
    for tag in args.tag:
        report[tag] = score_tag(store, tag, fit_actions, args.context)
    if args.checkpoint:
        report["model"] = score_model(args, store, held, fit_actions)
    print(json.dumps(report))


def score_tag(store, tag: str, fit_actions: list[np.ndarray], context: str) -> dict:
    """The expert-fitted table on ``tag``'s episodes: the executed actions as context, the expert's answer."""
    entries = [e for e in store.entries if e.tag == tag]
    if not entries:
        raise SystemExit(f"action_history_baseline: no episodes tagged {tag!r} (tags: {store.tags})")
    sequences = [store.action_arrays(e.index) for e in entries]
    steps = sum(len(a["oracle_actions"]) for a in sequences)
    expert_steps = sum(int((a["actions"] == a["oracle_actions"]).sum()) for a in sequences)
    blind = {}
    for j in sorted({int(x) for x in context.split(",")}):
        table = fit(fit_actions, j)
        right = sum(int((predict(table, a["actions"], j) == a["oracle_actions"]).sum()) for a in sequences)
        blind[str(j)] = round(right / steps, 3)
    return {
        "episodes": len(entries),
        "steps": steps,
        "executed_the_experts_action": round(expert_steps / steps, 3),
        "blind_accuracy_by_context": blind,
    }


def score_model(args, store, held, fit_actions) -> dict:
    """The checkpoint's teacher-forced accuracy where the blind predictor (its own window) is right or not."""
    import torch

    from signnav.episodes.format import spread_evenly
    from signnav.models import StartInputs, load_checkpoint
    from signnav.training.batches import EpisodeBatches, cut_episode

    torch.set_num_threads(args.threads)
    model, _ = load_checkpoint(args.checkpoint)
    model.eval()
    context = model.config.history_length - 1
    j = min(max(1, context), max(int(x) for x in args.context.split(",")))
    table = fit(fit_actions, j)
    loader = EpisodeBatches(store, 1024, 96, 0, context, coefficient=1.0, epochs=1)
    chosen = spread_evenly(sorted(held, key=lambda e: e.episode_id), args.model_episodes)
    counts = collections.Counter()
    for entry in chosen:
        label = store.oracle_actions(entry.index)
        guess = predict(table, label, j)
        pieces = cut_episode(entry.index, entry.length, 96, context)
        batch = loader.load(pieces)
        keys = ("rgb", "depth", "hint", "hint_box", "hint_visible", "prev_action", "mask")
        with torch.inference_mode():
            predicted = model(StartInputs(**{k: batch[k] for k in keys})).float().argmax(-1)
        scored = batch["loss_mask"]
        picks = predicted[scored].numpy()  # the scored steps of the pieces, in order: the episode's steps
        if len(picks) != len(label):
            raise SystemExit(f"action_history_baseline: episode {entry.episode_id}: pieces do not cover it")
        blind_right = guess == label
        model_right = picks == label
        counts["steps"] += len(label)
        counts["model_right"] += int(model_right.sum())
        counts["same_as_blind"] += int((picks == guess).sum())
        counts["blind_right"] += int(blind_right.sum())
        counts["model_right_where_blind_right"] += int((model_right & blind_right).sum())
        counts["model_right_where_blind_wrong"] += int((model_right & ~blind_right).sum())
    n, b = counts["steps"], counts["blind_right"]
    return {
        "checkpoint": args.checkpoint,
        "episodes": len(chosen),
        "steps": n,
        "blind_context": j,
        "model_accuracy": round(counts["model_right"] / n, 3),
        "blind_accuracy": round(b / n, 3),
        "model_picks_the_blind_action": round(counts["same_as_blind"] / n, 3),
        "model_accuracy_where_blind_right": round(counts["model_right_where_blind_right"] / max(b, 1), 3),
        "model_accuracy_where_blind_wrong": round(counts["model_right_where_blind_wrong"] / max(n - b, 1), 3),
        "steps_where_blind_wrong": n - b,
    }


if __name__ == "__main__":
    main()
