"""Where an agent's NDTW comes from: its direct successes, its detours, its failures.

Usage: .venv/bin/python benchmarks/ndtw_breakdown.py --eval runs/eval/A [--eval runs/eval/B ...] \
    [--direct 1.2]

NDTW at the 1 m threshold, exp(-DTW / (|R| x 1 m)) with |R| the reference's points (about four a metre), is
near 1 for a path that keeps within a few decimetres of the reference and near 0 for one that strays a few
metres from it for a while, however it ends. So an agent's mean NDTW is, nearly, the share of its episodes
that go straight to the goal times how closely those track the reference. For each `signnav eval` folder
(its ``episodes.jsonl``) this prints one JSON line: SR and NDTW (at 1 m and 3 m), and the episodes sorted
into

- ``direct``: a success whose path is at most ``--direct`` times the reference's length;
- ``detour``: a success with a longer path;
- ``fail``: not a success;

with each class's share and mean NDTW, overall and by building type (the scene id's prefix: hospital,
office, airport). It reads only the records, so it runs in a second.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from signnav.errors import SignnavError
from signnav.evaluation.runfolder import read_records


def breakdown(rows: list[dict], direct: float) -> dict:
    """The classes' shares and mean NDTW over ``rows`` (records of ``episodes.jsonl``)."""
    ndtw = np.array([r["ndtw"] for r in rows], float)
    classes = np.array([episode_class(r, direct) for r in rows])
    out: dict = {"episodes": len(rows), "ndtw": round(float(ndtw.mean()), 4)}
    for name in ("direct", "detour", "fail"):
        chosen = classes == name
        out[name] = {
            "share": round(float(chosen.mean()), 4),
            "ndtw": round(float(ndtw[chosen].mean()), 4) if chosen.any() else None,
        }
    return out


def episode_class(row: dict, direct: float) -> str:
    if not row["success"]:
        return "fail"
    reference = max(float(row["reference_length_m"]), 1e-6)
    return "direct" if float(row["path_length_m"]) <= direct * reference else "detour"


def summarise(folder: Path, direct: float) -> dict:
    try:
        rows = read_records(folder)
    except SignnavError as error:
        raise SystemExit(str(error)) from None
    if not rows:
        raise SystemExit(f"{folder}: no episodes")
    by_kind: dict[str, list[dict]] = {}
    for row in rows:
        by_kind.setdefault(str(row["scene_id"]).split("-")[0], []).append(row)
    return {
        "eval": str(folder),
        "sr": round(float(np.mean([r["success"] for r in rows])), 4),
        "ndtw_3m": round(float(np.mean([r["ndtw_3m"] for r in rows])), 4),
        **breakdown(rows, direct),
        "by_building": {kind: breakdown(group, direct) for kind, group in sorted(by_kind.items())},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--eval", action="append", required=True, type=Path, help="a signnav eval folder")
    parser.add_argument("--direct", type=float, default=1.2, help="path / reference length of a direct one")
    args = parser.parse_args(argv)
    if args.direct < 1.0:
        parser.error(f"--direct must be at least 1, got {args.direct}")
    for folder in args.eval:
        print(json.dumps(summarise(folder, args.direct)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
