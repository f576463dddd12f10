"""The rule agent under each noise profile, and with the hint crop cut from its own image, as a Markdown
table.

Usage: python benchmarks/rule_robustness.py --data runs/lsi --split val_seen --episodes 100 --workers 2

Runs ``signnav eval --agent rule`` through the library (:func:`signnav.evaluation.evaluate`) once per noise
profile (clean, realistic, harsh), and once more clean with ``crop_from="observation"``, over the same N
episodes spread evenly over the split; each run's folder is ``OUT/{row}`` (resumed if it holds that run).
Prints a Markdown table (SR, NDTW, NDTW 3m, SPL, episodes a minute) and one JSON line per run on stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

from signnav.evaluation import EvalConfig, evaluate
from signnav.sim.noise import NOISE_NAMES

ROWS: tuple[tuple[str, str], ...] = (*((name, "sensor") for name in NOISE_NAMES), ("clean", "observation"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="runs/lsi")
    parser.add_argument("--split", default="val_seen")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out", type=Path, default=None, help="where the runs go (default: a new temp folder)"
    )
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="signnav-robustness-"))
    lines = [
        f"rule agent, {args.split} of `{args.data}`, {args.episodes} episodes, seed {args.seed}, "
        f"{args.workers} workers ({os.cpu_count()} CPUs, Python {platform.python_version()})",
        "",
        "| noise profile | hint crop from | SR | NDTW | NDTW 3m | SPL | episodes/min |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for noise, crop_from in ROWS:
        config = EvalConfig(
            agent="rule",
            data=args.data,
            split=args.split,  # type: ignore[arg-type]
            out=str(out / f"{noise}-{crop_from}"),
            episodes=args.episodes,
            workers=args.workers,
            seed=args.seed,
            noise=noise,  # type: ignore[arg-type]
            crop_from=crop_from,  # type: ignore[arg-type]
            pictures=0,
            progress=False,
        )
        summary = evaluate(config)
        keep = ("sr", "ndtw", "ndtw_3m", "spl", "episodes", "episodes_per_minute", "noise", "crop_from")
        print(json.dumps({k: summary.get(k) for k in keep}), file=sys.stderr)
        speed = summary.get("episodes_per_minute")
        lines.append(
            f"| {noise} | {crop_from} | {summary['sr']:.3f} | {summary['ndtw']:.3f} "
            f"| {summary['ndtw_3m']:.3f} | {summary['spl']:.3f} "
            f"| {'-' if speed is None else f'{speed:.0f}'} |"
        )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
