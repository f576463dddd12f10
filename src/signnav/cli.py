"""The ``signnav`` command: one subcommand per job, each parsing its flags and calling one library function.

A user's mistake (a bad file, flag or folder) prints one line, ``signnav: error: ...``, and exits 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return 2
    import warnings

    from signnav.errors import SignnavError

    warnings.showwarning = _one_line_warning
    try:
        return int(args.run(args) or 0)
    except SignnavError as exc:
        print(f"signnav: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("signnav: interrupted; run the same command again to resume", file=sys.stderr)
        return 130


def _parser() -> argparse.ArgumentParser:
    from signnav.agents import AGENTS

    parser = argparse.ArgumentParser(
        prog="signnav", description="Signage-driven robot navigation in large buildings."
    )
    parser.add_argument("--version", action="version", version=_version())
    commands = parser.add_subparsers(title="commands")

    dataset = commands.add_parser("dataset", help="build and check datasets").add_subparsers(
        title="dataset commands"
    )
    build = dataset.add_parser("build", help="build a dataset of buildings with signs and episodes")
    source = build.add_mutually_exclusive_group(required=True)
    source.add_argument(
        "--preset", help="lsi (the paper's LSI-Dataset), long-horizon (Table II), tiny (test size), bench"
    )
    source.add_argument(
        "--scenes", nargs="+", metavar="SCENE", help="your own scenes (.json files or folders of them)"
    )
    build.add_argument("--out", required=True, type=Path, help="output folder")
    build.add_argument("--seed", type=int, default=0)
    build.add_argument("--workers", type=int, default=2, help="processes building scenes in parallel")
    build.add_argument("--overwrite", action="store_true", help="replace whatever the output folder holds")
    build.add_argument("--no-pictures", action="store_true", help="do not write top-down pictures")
    build.add_argument("--labels", action="store_true", help="signs show place names beside the arrows")
    build.add_argument(
        "--episodes", type=int, default=None, help="with --scenes: episodes in all (100 a scene)"
    )
    build.add_argument("--split", default="val_unseen", help="with --scenes: the split of the episodes")
    build.add_argument("--quiet", action="store_true", help="no progress bar")
    build.set_defaults(run=_dataset_build)
    check = dataset.add_parser("check", help="verify a dataset's files and episodes")
    check.add_argument("data", type=Path)
    check.add_argument(
        "--episodes", type=int, default=None, help="check only the first N episodes of each split"
    )
    check.set_defaults(run=_dataset_check)

    scenes = commands.add_parser("scenes", help="make, import and look at buildings").add_subparsers(
        title="scenes commands"
    )
    gen = scenes.add_parser("generate", help="generate one procedural building with signs")
    gen.add_argument("--kind", required=True, choices=["hospital", "airport", "office"])
    gen.add_argument("--area", type=float, default=1000.0, help="target floor area, m2 (300 to 10000)")
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--name", default="", help="scene id (default KIND-sSEED)")
    gen.add_argument("--labels", action="store_true", help="draw place names beside the arrows")
    gen.add_argument("--out", required=True, type=Path, help="output folder")
    gen.set_defaults(run=_scenes_generate)
    imp = scenes.add_parser(
        "import-map", help="import a ROS map_server map (.yaml with .pgm/.png) as a building"
    )
    imp.add_argument("map", type=Path, help="the map's .yaml file")
    imp.add_argument("--places", type=Path, default=None, help="YAML/JSON file of named points")
    imp.add_argument("--agent-radius", type=float, default=0.2)
    imp.add_argument("--name", default="")
    imp.add_argument("--seed", type=int, default=0)
    imp.add_argument("--free-thresh", type=float, default=None, help="override the map's free_thresh")
    imp.add_argument("--occupied-thresh", type=float, default=None, help="override the map's occupied_thresh")
    imp.add_argument(
        "--max-map-pixels",
        type=int,
        default=None,
        help="largest map image, pixels (default 100000000: 10000 x 10000)",
    )
    imp.add_argument(
        "--max-map-area-m2",
        type=float,
        default=None,
        help="largest box round the map's free space, m2 (default 250000: 500 x 500 m; about 50 KB of memory "
        "per m2)",
    )
    imp.add_argument("--out", required=True, type=Path)
    imp.set_defaults(run=_scenes_import)
    show = scenes.add_parser("show", help="draw a saved scene from above (PNG)")
    show.add_argument("scene", type=Path, help="the scene's .json (or .glb)")
    show.add_argument("--out", required=True, type=Path, help="PNG file to write")
    show.add_argument("--paths", type=int, default=6, help="sample reference paths to draw")
    show.add_argument("--seed", type=int, default=0)
    show.set_defaults(run=_scenes_show)

    render = commands.add_parser("render", help="videos of agents in the simulator").add_subparsers(
        title="render commands"
    )
    video = render.add_parser("episode", help="an agent's run through one episode: RGB, depth, hint, map")
    video.add_argument("--data", required=True, type=Path, help="a dataset folder")
    video.add_argument("--split", default="val_unseen")
    video.add_argument("--episode", required=True, type=int, help="episode id")
    video.add_argument("--agent", default="oracle", help=f"the agent: {', '.join(sorted(AGENTS))}")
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
    ev.add_argument("--agent", required=True, help=f"the agent: {', '.join(sorted(AGENTS))}")
    ev.add_argument("--data", required=True, type=Path, help="a dataset folder")
    ev.add_argument("--split", required=True)
    ev.add_argument(
        "--episodes", type=int, default=None, help="N episodes spread evenly over the split (default: all)"
    )
    ev.add_argument("--checkpoint", type=Path, default=None, help="weights for a learned agent")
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

    tr = commands.add_parser(
        "train", help="train START: teacher forcing, then DAgger (resumes when run again)"
    )
    tr.add_argument("--config", default="small", help="the START preset: small (trains on a CPU) or paper")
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

    bench = commands.add_parser("bench", help="speed benchmarks").add_subparsers(title="bench commands")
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
    policy = bench.add_parser("policy", help="START's parameters, training frames/s and ms per step (JSON)")
    policy.add_argument("--batch", type=int, default=8, help="training batch: episodes")
    policy.add_argument("--length", type=int, default=32, help="training batch: steps per episode")
    policy.add_argument("--iters", type=int, default=5, help="timed training updates")
    policy.add_argument("--steps", type=int, default=20, help="timed inference steps")
    policy.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    policy.set_defaults(run=_bench_policy)
    return parser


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


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"signnav: warning: {message}", file=sys.stderr)


def _version() -> str:
    from signnav import __version__

    return f"signnav {__version__}"


def _dataset_build(args: argparse.Namespace) -> int:
    from signnav.datasets.build import BuildConfig, build_dataset
    from signnav.datasets.from_scenes import ScenesBuildConfig, build_from_scenes
    from signnav.errors import SignnavError

    common = dict(
        out=args.out,
        seed=args.seed,
        overwrite=args.overwrite,
        workers=args.workers,
        pictures=not args.no_pictures,
        progress=not args.quiet,
    )
    if args.scenes:
        if args.labels:
            raise SignnavError("--labels is a fact of each scene (scenes generate --labels), not of --scenes")
        config = ScenesBuildConfig(
            scenes=tuple(args.scenes), episodes=args.episodes, split=args.split, **common
        )
        manifest = build_from_scenes(config)
    else:
        if args.episodes is not None or args.split != "val_unseen":
            raise SignnavError("--episodes and --split go with --scenes; a preset sets its own")
        manifest = build_dataset(BuildConfig(preset=args.preset, labels=args.labels, **common))
    summary = {k: v for k, v in manifest.items() if k not in ("files", "scenes", "coverage_failures")}
    summary["scenes"] = len(manifest["scenes"])
    print(json.dumps(summary, indent=1))
    return 0


def _dataset_check(args: argparse.Namespace) -> int:
    from signnav.datasets.check import check_dataset

    report = check_dataset(args.data, args.episodes)
    print(report.summary())
    return 0 if report.ok else 1


def _scenes_generate(args: argparse.Namespace) -> int:
    from signnav.datasets.scenes import generate_scene

    print(
        json.dumps(
            generate_scene(args.kind, args.area, args.seed, args.out, args.name, args.labels), indent=1
        )
    )
    return 0


def _scenes_import(args: argparse.Namespace) -> int:
    from signnav.datasets.scenes import import_map_scene

    summary = import_map_scene(
        args.map,
        args.out,
        args.places,
        args.agent_radius,
        args.name,
        args.seed,
        args.free_thresh,
        args.occupied_thresh,
        args.max_map_pixels,
        args.max_map_area_m2,
    )
    print(json.dumps(summary, indent=1))
    return 0


def _scenes_show(args: argparse.Namespace) -> int:
    from signnav.datasets.scenes import show_scene

    print(json.dumps(show_scene(args.scene, args.out, args.paths, args.seed)))
    return 0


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


def _eval(args: argparse.Namespace) -> int:
    from signnav.evaluation import EvalConfig, evaluate

    options = EvalConfig(
        agent=args.agent,
        data=str(args.data),
        split=args.split,
        out=str(args.out),
        episodes=args.episodes,
        checkpoint=str(args.checkpoint) if args.checkpoint else None,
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


def _bench_sim(args: argparse.Namespace) -> int:
    from signnav.env.bench import bench_sim

    result = bench_sim(args.data, args.cache, args.scene, args.seconds)
    text = json.dumps(result, indent=1)
    if args.out is not None:
        from signnav.fileio import atomic_write_bytes

        atomic_write_bytes(args.out, (text + "\n").encode())
    print(text)
    return 0


def _train(args: argparse.Namespace) -> int:
    from signnav.errors import SignnavError

    try:
        from signnav.training.config import TrainConfig
        from signnav.training.train import train
    except ImportError:
        raise SignnavError("train needs torch: pip install 'signnav[learn]'") from None
    fields = _assignments(args.set, "--set")
    model = _assignments(args.model_set, "--model-set")
    if args.hint_weights is not None:
        model["hint_weights"] = str(args.hint_weights)
    config = TrainConfig.from_dict(
        {
            "data": str(args.data),
            "out": str(args.out),
            "model": args.config,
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
    summary = train(config)
    print(json.dumps(summary, indent=1))
    if not summary["finished"] and args.stage != "teacher":
        print("signnav: the run stopped part way; run the same command again to go on", file=sys.stderr)
    return 0


def _assignments(items: list[str], flag: str) -> dict:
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


if __name__ == "__main__":
    sys.exit(main())
