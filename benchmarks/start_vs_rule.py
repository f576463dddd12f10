"""START checkpoints beside the rule agent on the same episodes, as a Markdown table (the paper's Tables I and
IV).

Usage: python benchmarks/start_vs_rule.py --data runs/lsi --split val_unseen --workers 2 \
    --start dagger=checkpoints/start-small.safetensors --start teacher=runs/start-small/teacher.safetensors \
    --start bare=checkpoints/start-small.safetensors --agent-set bare:look_for_sign=false \
    --agent-set bare:unstick=false --agent-set bare:explore=false --agent-set bare:look_again=null \
    --agent-set bare:hand_over=null

Runs ``signnav eval`` through the library (:func:`signnav.evaluation.evaluate`) for the rule agent and for
each ``--start NAME=CHECKPOINT`` (with agent options ``--agent-set NAME:OPTION=VALUE``), over the same N
episodes (all of the split by default) with the same seed;
each run's folder is ``OUT/{split}/{name}`` and is resumed if it holds that run, so a long comparison can be
stopped and taken up again. Prints the table, with the paper's START figures for the split (on an lsi
dataset), then SR per kind of building where the buildings run are of several kinds, then every run against
the first paired by episode (``signnav compare``: the differences with their 95 % intervals, McNemar's exact
p), and one JSON line per run on stderr. Each agent sees images of its own size (START its model's, the rule
agent 128 x 128). Where the runs read back were made on different machines, says which (a learned agent's
figures depend a little on the CPU).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

from signnav.cli.runs import agent_options
from signnav.errors import SignnavError
from signnav.evaluation import EvalConfig, evaluate
from signnav.evaluation.compare import compare_runs
from signnav.evaluation.compare import markdown as paired_markdown
from signnav.machine import NOT_RECORDED, label

# The paper's START (Table I): SR, NDTW, SDTW.
PAPER = {"val_seen": (0.90, 0.80, 0.76), "val_unseen": (0.80, 0.74, 0.67)}
COLUMNS = ("sr", "ndtw", "sdtw", "ndtw_3m", "sdtw_3m", "spl", "nav_error_m", "ended_by_max_steps")


def _named(text: str) -> tuple[str, str]:
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError(f"expected NAME=CHECKPOINT, got {text!r}")
    return name, path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="runs/lsi")
    parser.add_argument("--split", default="val_unseen")
    parser.add_argument("--episodes", type=int, default=None, help="N spread over the split (default: all)")
    parser.add_argument(
        "--offset", type=int, default=0, help="with --episodes N: each taken this many on (disjoint sets)"
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--start", type=_named, action="append", default=[], metavar="NAME=CHECKPOINT")
    parser.add_argument(
        "--agent-set", action="append", default=[], metavar="NAME:OPTION=VALUE", help="an option of run NAME"
    )
    parser.add_argument("--no-rule", action="store_true", help="leave the rule agent out")
    parser.add_argument("--out", type=Path, default=Path("runs/eval/start-vs-rule"))
    args = parser.parse_args()
    runs = ([] if args.no_rule else [("rule", "rule", None)]) + [
        (name, "start", path) for name, path in args.start
    ]
    if not runs:
        parser.error("nothing to evaluate: give --start NAME=CHECKPOINT or leave out --no-rule")
    options: dict[str, list[str]] = {}
    for text in args.agent_set:
        name, sep, pair = text.partition(":")
        if not sep or name not in {run[0] for run in runs}:
            parser.error(f"--agent-set takes NAME:OPTION=VALUE for a run's NAME, got {text!r}")
        options.setdefault(name, []).append(pair)
    lines = [
        f"`{args.data}` {args.split}, {args.episodes or 'all'} episodes"
        + (f" (offset {args.offset})" if args.offset else "")
        + f", seed {args.seed}, {args.workers} "
        f"workers ({os.cpu_count()} CPUs, Python {platform.python_version()})",
        "",
        "| agent | episodes | SR | NDTW | SDTW | NDTW 3m | SDTW 3m | SPL | NE (m) | at step limit |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    by_kind: dict[str, dict[str, dict]] = {}
    machines: dict[str, list[str]] = {}
    for name, agent, checkpoint in runs:
        config = EvalConfig(
            agent=agent,
            data=args.data,
            split=args.split,  # type: ignore[arg-type]
            out=str(args.out / args.split / name),
            episodes=args.episodes,
            offset=args.offset,
            checkpoint=checkpoint,
            agent_options=agent_options(options.get(name, [])),
            workers=args.workers,
            seed=args.seed,
            pictures=0,
            progress=False,
        )
        summary = evaluate(config)
        print(
            json.dumps(
                {"name": name, "checkpoint": checkpoint, "options": options.get(name, [])}
                | {k: summary[k] for k in COLUMNS}
            ),
            file=sys.stderr,
        )
        cells = [f"{summary[k]:.3f}" for k in COLUMNS[:-2]]
        cells += [f"{summary['nav_error_m']:.2f}", str(summary["ended_by_max_steps"])]
        lines.append(f"| {name} | {summary['episodes']} | " + " | ".join(cells) + " |")
        by_kind[name] = summary.get("by_kind", {})
        machines[name] = [label(m) for m in summary.get("machines") or [{"cpu": NOT_RECORDED}]]
    preset = json.loads((Path(args.data) / "manifest.json").read_text()).get("preset")
    if args.split in PAPER and preset == "lsi":  # the paper's figures are for its dataset, our lsi preset
        sr, ndtw, sdtw = PAPER[args.split]
        lines.append(f"| paper's START | | {sr:.2f} | {ndtw:.2f} | {sdtw:.2f} | | | | | |")
    kinds = sorted({kind for split in by_kind.values() for kind in split})
    if kinds:  # the buildings run are of several kinds: SR per kind, one column a run
        names = [run[0] for run in runs]
        lines += ["", "| SR by kind of building | episodes | " + " | ".join(names) + " |"]
        lines.append("| --- " * (len(names) + 2) + "|")
        for kind in kinds:
            count = next(split[kind]["episodes"] for split in by_kind.values() if kind in split)
            cells = [f"{by_kind[n][kind]['sr']:.3f}" if kind in by_kind[n] else "-" for n in names]
            lines.append(f"| {kind} | {count} | " + " | ".join(cells) + " |")
    if len(runs) > 1:  # each run against the first (the rule agent, unless left out), paired by episode
        result = compare_runs([args.out / args.split / name for name, _, _ in runs])
        lines += ["", paired_markdown(result).rstrip()]
    # A learned agent's figures depend a little on the CPU: say so where the runs may not share one.
    known = {tuple(m for m in ran if m != NOT_RECORDED) for ran in machines.values()} - {()}
    unknown = any(NOT_RECORDED in ran for ran in machines.values())
    if len(known) > 1 or unknown:
        said = "ran on different machines" if len(known) > 1 else "may have run on different machines"
        lines += ["", f"The runs {said} (compare learned agents on one: signnav.machine):"]
        lines += [f"- {name}: {'; then '.join(ran)}" for name, ran in machines.items()]
    print("\n".join(lines))


if __name__ == "__main__":
    try:
        main()
    except SignnavError as error:
        sys.exit(f"error: {error}")
