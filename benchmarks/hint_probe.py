"""Does a START checkpoint's hint encoder tell the arrows apart? A linear probe on its hint features.

Usage: .venv/bin/python benchmarks/hint_probe.py \
    --checkpoint src/signnav/checkpoints/start-small.safetensors --data runs/lsi --episodes 60

The expert runs ``--episodes`` val_seen episodes (spread evenly over the split) at the checkpoint's image and
crop sizes; every hint crop in view is labelled with the arrow class the rule agent's glyph reader
(:func:`signnav.agents.rule.arrows.read_arrow`, template matching) sees in it, and encoded by the checkpoint's
hint CNN. A softmax regression is fitted on the features of three quarters of the scenes and scored on the
crops of the others. A held-out accuracy near the training one says the features carry the arrow (what is
left is the reader's own errors); a low one says the policy cannot act on what the sign says. Prints one
JSON line: the label counts and both accuracies. Seeded: the same arguments give the same figures.
"""

from __future__ import annotations

import argparse
import collections
import json

import numpy as np
import torch

from signnav.agents.rule.arrows import read_arrow
from signnav.env.config import sim_config
from signnav.env.data import Dataset
from signnav.episodes.format import spread_evenly
from signnav.models import load_checkpoint
from signnav.training.data import collect_expert


def fit_probe(features: np.ndarray, labels: np.ndarray, held_out: np.ndarray, seed: int = 0) -> tuple:
    """Softmax regression on standardised features: (training accuracy, held-out accuracy)."""
    torch.manual_seed(seed)
    x = torch.tensor(features, dtype=torch.float32)
    train = torch.tensor(~held_out)
    x = (x - x[train].mean(0)) / (x[train].std(0) + 1e-6)
    y = torch.tensor(labels)
    layer = torch.nn.Linear(x.shape[1], int(labels.max()) + 1)
    optimiser = torch.optim.Adam(layer.parameters(), lr=1e-2, weight_decay=1e-4)
    for _ in range(500):
        optimiser.zero_grad()
        torch.nn.functional.cross_entropy(layer(x[train]), y[train]).backward()
        optimiser.step()
    with torch.no_grad():
        right = layer(x).argmax(1) == y
    return round(float(right[train].float().mean()), 3), round(float(right[~train].float().mean()), 3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--data", required=True, help="a signnav dataset folder")
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(1)
    model, _ = load_checkpoint(args.checkpoint)
    model.eval()
    config = model.config
    sim = sim_config(width=config.image_width, height=config.image_height, crop_size=config.hint_size)
    episodes = list(Dataset(args.data, max_scenes=1).episodes("val_seen"))
    ids = [e.episode_id for e in spread_evenly(episodes, args.episodes)]
    count = len(ids)
    sequences = collect_expert(args.data, "val_seen", ids, sim, workers=args.workers)
    crops = np.concatenate([s.hint[s.hint_visible.astype(bool)] for s in sequences])
    scenes = np.concatenate([[s.scene_id] * int(s.hint_visible.sum()) for s in sequences])
    names = [str(read_arrow(crop)[0]) for crop in crops]
    classes = sorted(set(names))
    labels = np.array([classes.index(n) for n in names])
    with torch.inference_mode():
        pixels = (torch.from_numpy(crops).permute(0, 3, 1, 2).float() / 255.0).to(model.dtype)
        features = model.hint_encoder(pixels).float().numpy()
    scene_names = sorted(set(scenes))
    held_out = np.isin(scenes, scene_names[::4])
    train_accuracy, held_out_accuracy = fit_probe(features, labels, held_out)
    row = {
        "checkpoint": args.checkpoint,
        "episodes": count,
        "crops": len(crops),
        "held_out_scenes": scene_names[::4],
        "labels": dict(collections.Counter(names)),
        "train_accuracy": train_accuracy,
        "held_out_accuracy": held_out_accuracy,
    }
    print(json.dumps(row))


if __name__ == "__main__":
    main()
