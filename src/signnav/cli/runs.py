"""``signnav render``, ``signnav eval``, ``signnav compare`` and ``signnav bench sim``: running agents and
measuring them."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def add_run_commands(commands, bench, agents) -> None:
    """``render episode``, ``eval``, ``compare`` and ``bench sim``; ``agents`` names the agents for the
    help."""
    render = commands.add_parser("render", help="videos of agents in the simulator").add_subparsers(
        title="render commands"
    )
    video = render.add_parser("episode", help="an agent's run through one episode: RGB, depth, hint, map")
    video.add_argument("--data", required=True, type=Path, help="a dataset folder")
    video.add_argument("--split", default="val_unseen")
    video.add_argument("--episode", required=True, type=int, help="episode id")
    video.add_argument("--agent", default="oracle", help=f"the agent: {', '.join(sorted(agents))}")
    video.add_argument("--out", required=True, type=Path, help="the video, .mp4 or .gif")
    video.add_argument("--width", type=int, default=128, help="image size, pixels (square)")
    video.add_argument("--renderer", choices=["fast", "mesh"], default="fast")
    video.add_argument("--max-steps", type=int, default=None, help="default: the episode's own step limit")
    video.add_argument("--fps", type=int, default=8)
    _noise_and_hint_arguments(video)
    video.set_defaults(run=_render_episode)

    ev = commands.add_parser(
        "eval", help="run an agent over a split and measure it (SR, NDTW, SDTW, SPL, ...)"
    )
    ev.add_argument("--agent", required=True, help=f"the agent: {', '.join(sorted(agents))}")
    ev.add_argument("--data", required=True, type=Path, help="a dataset folder")
    ev.add_argument("--split", required=True)
    ev.add_argument(
        "--episodes", type=int, default=None, help="N episodes spread evenly over the split (default: all)"
    )
    ev.add_argument(
        "--offset",
        type=int,
        default=0,
        help="with --episodes N: each of the N taken this many episodes on (0 to split size // N - 1 give "
        "disjoint sets)",
    )
    ev.add_argument("--checkpoint", type=Path, default=None, help="weights for a learned agent")
    ev.add_argument(
        "--agent-set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an option of the agent, e.g. look_for_sign=true for START (VALUE read as JSON, else text)",
    )
    ev.add_argument(
        "--out", required=True, type=Path, help="output folder (resumed if it holds this evaluation)"
    )
    ev.add_argument("--workers", type=int, default=1, help="local processes")
    ev.add_argument("--ray", default=None, help="a Ray cluster's address, or 'local' to start one here")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help="the step limit of every episode (default: 500, or 3 times the oracle's action count "
        "where that is more)",
    )
    ev.add_argument(
        "--width", type=int, default=None, help="image side, pixels (default: the agent's, or 128)"
    )
    ev.add_argument("--renderer", choices=["fast", "mesh"], default="fast")
    _noise_and_hint_arguments(ev)
    ev.add_argument("--pictures", type=int, default=8, help="top-down pictures of this many episodes")
    ev.add_argument("--overwrite", action="store_true", help="discard an earlier run in --out")
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(run=_eval)

    cmp = commands.add_parser(
        "compare",
        help="evaluation folders side by side, paired by episode (differences, intervals, McNemar's test)",
    )
    cmp.add_argument("baseline", type=Path, help="an evaluation folder (signnav eval --out): the baseline")
    cmp.add_argument("runs", type=Path, nargs="+", help="evaluation folders of the same episodes")
    cmp.add_argument("--json", action="store_true", help="print JSON (with SR per scene) instead of Markdown")
    cmp.add_argument("--out", type=Path, default=None, help="also write the output here")
    cmp.set_defaults(run=_compare)

    sim = bench.add_parser(
        "sim", help="frames per second of the renderers and steps per second of the env (JSON)"
    )
    sim.add_argument(
        "--data", type=Path, default=None, help="a dataset (default: build the bench preset once)"
    )
    sim.add_argument("--cache", type=Path, default=Path("runs/bench"), help="where the bench preset is built")
    sim.add_argument("--scene", default=None, help="scene id (default: the dataset's largest)")
    sim.add_argument("--seconds", type=float, default=3.0, help="time per measurement")
    sim.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    sim.set_defaults(run=_bench_sim)


def _noise_and_hint_arguments(parser: argparse.ArgumentParser) -> None:
    # Checked by the library, not by argparse choices, so that a bad name is a one-line error.
    parser.add_argument(
        "--noise", default="clean", help="noise profile: clean, realistic or harsh (hint, actuation, depth)"
    )
    parser.add_argument(
        "--crop-from",
        default="sensor",
        help="cut the hint crop from the 1280 px 'sensor' (default) or the agent's own 'observation'",
    )
    parser.add_argument(
        "--no-arrival-hint", action="store_true", help="never give a place's arrival mark as the hint"
    )


def _render_episode(args: argparse.Namespace) -> int:
    from signnav.errors import SignnavError
    from signnav.evaluation.video import render_episode_video

    if not 8 <= args.width <= 2048 or args.fps < 1 or (args.max_steps is not None and args.max_steps < 1):
        raise SignnavError("--width must be in [8, 2048], --fps and --max-steps at least 1")
    summary = render_episode_video(
        args.data,
        args.split,
        args.episode,
        args.agent,
        args.out,
        args.width,
        args.renderer,
        args.max_steps,
        args.fps,
        noise=args.noise,
        crop_from=args.crop_from,
        arrival_hint=not args.no_arrival_hint,
    )
    print(json.dumps(summary, indent=1))
    return 0


def agent_options(pairs: list[str]) -> dict[str, Any]:
    """``--agent-set NAME=VALUE`` pairs as keyword arguments: VALUE as JSON (``true``, ``3``, ``[1, 2]``), or
    as text where it is not JSON."""
    from signnav.errors import SignnavError

    options: dict[str, Any] = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or not name.isidentifier():
            raise SignnavError(f"--agent-set takes NAME=VALUE, got {pair!r}")
        try:
            options[name] = json.loads(text)
        except json.JSONDecodeError:
            options[name] = text
    return options


def _eval(args: argparse.Namespace) -> int:
    from signnav.evaluation import EvalConfig, evaluate

    options = EvalConfig(
        agent=args.agent,
        data=str(args.data),
        split=args.split,
        out=str(args.out),
        episodes=args.episodes,
        offset=args.offset,
        checkpoint=str(args.checkpoint) if args.checkpoint else None,
        agent_options=agent_options(args.agent_set),
        workers=args.workers,
        ray=args.ray,
        seed=args.seed,
        max_steps=args.max_steps,
        width=args.width,
        renderer=args.renderer,
        noise=args.noise,
        crop_from=args.crop_from,
        arrival_hint=not args.no_arrival_hint,
        pictures=args.pictures,
        progress=not args.quiet,
        overwrite=args.overwrite,
    )
    summary = evaluate(options)
    print(json.dumps(summary, indent=1, sort_keys=True))
    return 0


def _compare(args: argparse.Namespace) -> int:
    from signnav.errors import SignnavError
    from signnav.evaluation.compare import compare_runs, markdown

    if args.out is not None and args.out.is_dir():
        raise SignnavError(f"--out {args.out} is a folder; give a file to write the comparison to")
    result = compare_runs([args.baseline, *args.runs])
    text = json.dumps(result, indent=1) + "\n" if args.json else markdown(result)
    if args.out is not None:
        from signnav.fileio import atomic_write_bytes

        atomic_write_bytes(args.out, text.encode())
    print(text, end="")
    return 0


def _bench_sim(args: argparse.Namespace) -> int:
    from signnav.env.bench import bench_sim

    result = bench_sim(args.data, args.cache, args.scene, args.seconds)
    text = json.dumps(result, indent=1)
    if args.out is not None:
        from signnav.fileio import atomic_write_bytes

        atomic_write_bytes(args.out, (text + "\n").encode())
    print(text)
    return 0
