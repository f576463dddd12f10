"""A training run's loss curve as CSV, from its TensorBoard logs: one row per update (update, loss, lr).

Usage: .venv/bin/python scripts/training_log.py runs/start-small --out training-loss.csv

A run resumed in pieces has one event file per piece, and the updates between a piece's last checkpoint and
its stop are done again by the next piece: the later piece's value is kept, which is the one the resumed run
went on from. The validation scores are in the run's ``history.jsonl``.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a signnav train --out folder")
    parser.add_argument("--out", type=Path, required=True, help="the CSV file to write")
    args = parser.parse_args()
    events = sorted((args.run / "tensorboard").glob("events.out.tfevents.*"), key=lambda p: p.stat().st_mtime)
    if not events:
        print(f"training_log: {args.run / 'tensorboard'} holds no TensorBoard event files", file=sys.stderr)
        return 2
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    rows: dict[int, dict[str, float]] = {}
    for path in events:
        accumulator = EventAccumulator(str(path), size_guidance={"scalars": 0})
        accumulator.Reload()
        for tag in ("train/loss", "train/lr"):
            if tag in accumulator.Tags()["scalars"]:
                for event in accumulator.Scalars(tag):
                    rows.setdefault(event.step, {})[tag.split("/")[1]] = event.value
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["update", "loss", "lr"])
    for update in sorted(rows):
        loss, lr = rows[update].get("loss", float("nan")), rows[update].get("lr", float("nan"))
        writer.writerow([update, f"{loss:.5f}", f"{lr:.3e}"])
    temporary = args.out.with_name(args.out.name + ".tmp")
    temporary.write_text(text.getvalue())
    temporary.replace(args.out)
    print(f"training_log: {len(rows)} updates -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
