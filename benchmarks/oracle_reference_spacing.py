"""How much the oracle's NDTW would gain from reference paths resampled at exactly 0.25 m.

The datasets' reference paths are resampled evenly at about 0.25 m (``geometry.resample_polyline`` adjusts the
step so that it divides the length); the agent's steps are exactly 0.25 m, so its positions drift out of phase
with the reference's points. This runs the oracle on every ``--every``-th episode of a split twice, against
the stored path and against the same path resampled at exactly 0.25 m (a shorter last step), and prints SR and
NDTW.

    .venv/bin/python benchmarks/oracle_reference_spacing.py --data runs/lsi --split val_unseen --every 8
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from signnav import metrics
from signnav.env.data import Dataset
from signnav.sim.simulator import SimConfig, Simulator


def exact_spacing(points: np.ndarray, spacing: float = 0.25) -> np.ndarray:
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(0.0, cum[-1], spacing)
    if cum[-1] - s[-1] > 1e-6:
        s = np.append(s, cum[-1])
    return np.column_stack([np.interp(s, cum, points[:, k]) for k in range(points.shape[1])])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True)
    parser.add_argument("--split", default="val_unseen")
    parser.add_argument("--every", type=int, default=8)
    args = parser.parse_args()
    dataset, config = Dataset(args.data), SimConfig()
    results: dict[str, list[tuple[bool, float]]] = {"stored": [], "exact_0.25": []}
    for episode in dataset.episodes(args.split)[:: args.every]:
        assets = dataset.assets(episode.scene_id, config)
        for name, reference in (
            ("stored", episode.reference_path),
            ("exact_0.25", exact_spacing(episode.reference_path)),
        ):
            sim = Simulator(config)
            sim.reset(assets, replace(episode, reference_path=reference))
            while not sim.stopped and sim.steps < config.max_steps:
                sim.step(sim.oracle_action())
            path = metrics.clean_path(np.array(sim.path))
            results[name].append((sim.succeeded(), metrics.ndtw(path, reference[:, :2])))
    for name, rows in results.items():
        print(
            f"{name}: {len(rows)} episodes, SR {np.mean([r[0] for r in rows]):.3f}, "
            f"NDTW {np.mean([r[1] for r in rows]):.4f}"
        )


if __name__ == "__main__":
    main()
