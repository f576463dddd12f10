"""``signnav dataset ...`` and ``signnav scenes ...``: the buildings and the datasets."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_world_commands(commands) -> None:
    """``dataset build``, ``dataset check`` and the ``scenes`` commands."""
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
