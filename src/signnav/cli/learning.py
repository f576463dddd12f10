"""``signnav train``, ``signnav viz attention`` and ``signnav bench policy``: the learning stage (torch)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_learning_commands(commands, bench) -> None:
    """``train``, ``viz attention`` and ``bench policy``."""
    tr = commands.add_parser(
        "train", help="train START: teacher forcing, then DAgger (resumes when run again)"
    )
    tr.add_argument(
        "--config", default=None, help="the START preset: small (the default; trains on a CPU) or paper"
    )
    tr.add_argument(
        "--init",
        type=Path,
        default=None,
        help="start from this START checkpoint's weights (and, without --config, its model config)",
    )
    tr.add_argument(
        "--data", required=True, type=Path, help="a dataset folder (train learns, val_seen chooses)"
    )
    tr.add_argument("--out", required=True, type=Path, help="the run folder (resumed if it holds this run)")
    tr.add_argument("--stage", choices=["all", "teacher", "dagger"], default="all")
    tr.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="a TrainConfig field, e.g. --set teacher_epochs=4 (JSON values); repeatable",
    )
    tr.add_argument(
        "--model-set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="a StartConfig field of the preset, e.g. --model-set history_length=12; repeatable",
    )
    tr.add_argument(
        "--hint-weights", type=Path, default=None, help="ImageNet ResNet-50 weights (paper config)"
    )
    tr.add_argument("--max-updates", type=int, default=None, help="stop after this many updates (a piece)")
    tr.add_argument("--workers", type=int, default=2, help="processes that render episodes")
    tr.add_argument("--threads", type=int, default=2, help="torch threads for the updates")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--quiet", action="store_true", help="no progress bars")
    tr.set_defaults(run=_train)

    viz = commands.add_parser("viz", help="figures of learned policies").add_subparsers(title="viz commands")
    attention = viz.add_parser(
        "attention", help="where START's hint token looks, over the frames of an episode"
    )
    attention.add_argument(
        "--checkpoint", type=Path, default=None, help="a START checkpoint (default: the project's)"
    )
    attention.add_argument("--data", required=True, type=Path, help="a dataset folder")
    attention.add_argument("--split", default="val_unseen")
    attention.add_argument("--episode", required=True, type=int, help="episode id")
    attention.add_argument("--frames", type=int, default=6, help="panels, spread over the steps with a hint")
    attention.add_argument(
        "--follow", choices=["policy", "oracle"], default="policy", help="whose route the frames are on"
    )
    attention.add_argument("--out", required=True, type=Path, help="the figure, .png")
    attention.set_defaults(run=_viz_attention)

    policy = bench.add_parser("policy", help="START's parameters, training frames/s and ms per step (JSON)")
    policy.add_argument("--batch", type=int, default=8, help="training batch: episodes")
    policy.add_argument("--length", type=int, default=32, help="training batch: steps per episode")
    policy.add_argument("--iters", type=int, default=5, help="timed training updates")
    policy.add_argument("--steps", type=int, default=20, help="timed inference steps")
    policy.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    policy.set_defaults(run=_bench_policy)


def _train(args: argparse.Namespace) -> int:
    from signnav.errors import SignnavError

    try:
        from signnav.training.config import TrainConfig
        from signnav.training.train import train
    except ImportError:
        raise SignnavError("train needs torch: pip install 'signnav[learn]'") from None
    fields = parse_assignments(args.set, "--set")
    model = parse_assignments(args.model_set, "--model-set")
    if args.hint_weights is not None:
        model["hint_weights"] = str(args.hint_weights)
    preset = args.config or "small"
    if args.init is not None and args.config is None and not model:
        from signnav.models import load_checkpoint

        preset, model = "small", {**load_checkpoint(args.init)[0].config.to_dict(), "hint_weights": None}
    config = TrainConfig.from_dict(
        {
            "data": str(args.data),
            "out": str(args.out),
            "model": preset,
            "init": None if args.init is None else str(args.init),
            "stage": args.stage,
            "max_updates": args.max_updates,
            "workers": args.workers,
            "threads": args.threads,
            "seed": args.seed,
            "progress": not args.quiet,
            **fields,
            "model_overrides": {**fields.get("model_overrides", {}), **model},
        }
    )
    agent = None
    if config.deployed_agent:
        from signnav.agents.start import StartAgent

        agent = StartAgent  # made in each worker from the checkpoint it collects or is scored with
    summary = train(config, agent=agent)
    print(json.dumps(summary, indent=1))
    if not summary["finished"] and args.stage != "teacher":
        print("signnav: the run stopped part way; run the same command again to go on", file=sys.stderr)
    return 0


def parse_assignments(items: list[str], flag: str) -> dict:
    """``["a=1", "b=word"]`` -> ``{"a": 1, "b": "word"}`` (each value read as JSON, else kept as a string);
    SignnavError naming ``flag`` for an item that is not FIELD=VALUE."""
    from signnav.errors import SignnavError

    values = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise SignnavError(f"{flag} takes FIELD=VALUE, got {item!r}")
        try:
            values[name] = json.loads(text)
        except ValueError:
            values[name] = text  # a bare word is a string
    return values


def _viz_attention(args: argparse.Namespace) -> int:
    from signnav.errors import SignnavError

    try:
        from signnav.evaluation.attention import render_attention
    except ImportError:
        raise SignnavError("viz attention needs torch: pip install 'signnav[learn]'") from None
    summary = render_attention(
        args.checkpoint, args.data, args.split, args.episode, args.out, args.frames, follow=args.follow
    )
    print(json.dumps(summary, indent=1))
    return 0


def _bench_policy(args: argparse.Namespace) -> int:
    from signnav.errors import SignnavError

    if min(args.batch, args.length, args.iters, args.steps) < 1:
        raise SignnavError("--batch, --length, --iters and --steps must be at least 1")
    try:
        from signnav.models.bench import bench_policy
    except ImportError:
        raise SignnavError("bench policy needs torch: pip install 'signnav[learn]'") from None
    text = json.dumps(bench_policy(args.batch, args.length, args.iters, args.steps), indent=1)
    if args.out is not None:
        from signnav.fileio import atomic_write_bytes

        atomic_write_bytes(args.out, (text + "\n").encode())
    print(text)
    return 0
