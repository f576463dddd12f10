"""How often a START checkpoint picks the expert's action on a training run's stored episodes, step by step
(teacher forced: the model sees the episode's own frames and previous actions), by what the step is.

Usage: .venv/bin/python benchmarks/teacher_forced_accuracy.py --run runs/start-small \
    --checkpoint runs/start-small/best.safetensors --tag expert --tag dagger-4 --episodes 60

For each tag of the run's frame store (``expert``: teacher forcing's episodes; ``dagger-i``: iteration i's,
the learner's own states), ``--episodes`` of its episodes (spread evenly) are run through the model with the
causal history window it trains with, and the share of steps whose most likely action is the expert's is
printed (``either``: counting the expert's second opinion, ``oracle_alternatives``, as right too, where
the store has it): over all steps, with a hint in view or not, by how many steps ago a hint was last in view
(is the history window long enough?), where the expert changes action or repeats it, and by the expert's
action, and over the steps where the model would stop (``model STOP``: its accuracy there is the share
of its stops the expert agrees with). The expert's actions here are the labels the run learnt from. A low
share on the ``expert`` tag is what the model cannot fit; a lower one on a DAgger tag is what it has not
learnt of the states it gets itself into.
"""

from __future__ import annotations

import argparse
import json

import torch

from signnav.episodes.format import spread_evenly
from signnav.geometry import Action
from signnav.models import StartInputs, load_checkpoint
from signnav.training.batches import EpisodeBatches, cut_episode
from signnav.training.store import FrameStore

NAMES = ("STOP", "FORWARD", "LEFT", "RIGHT")


def steps_since_hint(visible: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(B, T) steps since a hint was last in view in each piece (0 where one is; -1 before the first)."""
    since = torch.full(visible.shape, -1, dtype=torch.int64)
    last = torch.full(visible.shape[:1], -1, dtype=torch.int64)
    for t in range(visible.shape[1]):
        last = torch.where(visible[:, t] & mask[:, t], torch.full_like(last, t), last)
        since[:, t] = torch.where(last >= 0, t - last, last)
    return since


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, help="a signnav train --out folder")
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--tag", action="append", default=None, help="a frame store tag (default: expert)")
    parser.add_argument("--episodes", type=int, default=60, help="episodes of each tag, spread evenly")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    store = FrameStore(f"{args.run}/frames")
    model, _ = load_checkpoint(args.checkpoint)
    model.eval()
    context = model.config.history_length - 1
    loader = EpisodeBatches(store, 1024, 96, 0, context, coefficient=1.0, epochs=1)
    for tag in args.tag or ["expert"]:
        entries = sorted((e for e in store.entries if e.tag == tag), key=lambda e: e.episode_id)
        if not entries:
            raise SystemExit(f"teacher_forced_accuracy: no episodes tagged {tag!r} (tags: {store.tags})")
        chosen = spread_evenly(entries, args.episodes)
        pieces = [p for e in chosen for p in cut_episode(e.index, e.length, 96, context)]
        counts: dict[str, list[int]] = {}
        for start in range(0, len(pieces), 16):
            batch = loader.load(pieces[start : start + 16])
            keys = ("rgb", "depth", "hint", "hint_box", "hint_visible", "prev_action", "mask")
            inputs = StartInputs(**{k: batch[k] for k in keys})
            with torch.inference_mode():
                predicted = model(inputs).float().argmax(-1)
            scored, label = batch["loss_mask"], batch["actions"]
            right, visible = predicted == label, batch["hint_visible"]
            either = right | (predicted == batch["alternatives"])
            changes = label != batch["prev_action"]
            since = steps_since_hint(visible, batch["mask"])
            groups = {
                "all": scored,
                "hint in view": scored & visible,
                "no hint": scored & ~visible,
                "hint 1-7 steps ago": scored & (since >= 1) & (since < 8),
                "hint 8-15 steps ago": scored & (since >= 8) & (since < 16),
                "hint 16+ steps ago": scored & (since >= 16),
                "no hint yet in the piece": scored & (since < 0),
                "expert changes action": scored & changes,
                "expert repeats action": scored & ~changes,
                **{f"expert {name}": scored & (label == a) for a, name in enumerate(NAMES)},
                # the share of the model's STOPs the expert agrees with (its STOP precision); the steps
                # against the expert's STOP steps say how much more or less often the model stops
                "model STOP": scored & (predicted == Action.STOP),
            }
            for name, where in groups.items():
                total = counts.setdefault(name, [0, 0, 0])
                total[0] += int((right & where).sum())
                total[1] += int((either & where).sum())
                total[2] += int(where.sum())
        row = {
            name: {"accuracy": round(r / max(n, 1), 3), "either": round(e / max(n, 1), 3), "steps": n}
            for name, (r, e, n) in counts.items()
        }
        print(json.dumps({"tag": tag, "episodes": len(chosen), "checkpoint": args.checkpoint, **row}))


if __name__ == "__main__":
    main()
