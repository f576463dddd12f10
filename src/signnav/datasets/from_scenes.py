"""A dataset from a user's own scenes: the map of their building (``scenes import-map``) or buildings made by
``scenes generate``, with episodes drawn as the lsi preset draws them, in the same format as every dataset.

    signnav dataset build --scenes lab.json office/ --out runs/mine --episodes 200

Every episode goes to one split (val_unseen by default: the buildings are new to any trained policy). Each
drawn episode's signage coverage is measured as in a preset build; one whose reference path the signs do not
guide is drawn again, up to a budget, after which the scene's remaining episodes are kept as drawn (an
imported building's signs cannot always guide every route) and the manifest says how many.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

from signnav import __version__
from signnav.datasets.build import check_seed, run_jobs
from signnav.datasets.folder import prepare_build_folder
from signnav.datasets.manifest import BUILD_DIR, DATASET_FORMAT, DATASET_VERSION
from signnav.episodes.format import SPLITS, Episode
from signnav.episodes.sampling import EpisodeSamplingConfig
from signnav.errors import SignnavError
from signnav.fileio import read_json_object, sha256_file, write_json

EPISODES_PER_SCENE = 100
REDRAW_BUDGET = 10  # draws per episode asked for before unguided episodes are kept


@dataclass(frozen=True)
class ScenesBuildConfig:
    """A dataset built from saved scenes.

    Attributes:
        scenes: scene files (``.json`` made by ``scenes import-map`` or ``scenes generate``), or folders of
            them.
        out: the dataset folder to write.
        episodes: episodes in all, spread evenly over the scenes (None: 100 a scene).
        split: the split that holds them.
        seed: the same seed gives the same bytes.
        sampling: reference-path lengths and goal radius (the lsi preset's by default).
        overwrite, workers, pictures, progress: as for :class:`~signnav.datasets.build.BuildConfig`.
    """

    scenes: tuple[str, ...]
    out: Path
    episodes: int | None = None
    split: Literal["train", "val_seen", "val_unseen"] = "val_unseen"
    seed: int = 0
    sampling: EpisodeSamplingConfig = field(default_factory=EpisodeSamplingConfig)
    overwrite: bool = False
    workers: int = 1
    pictures: bool = True
    progress: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "scenes", tuple(str(s) for s in self.scenes))
        object.__setattr__(self, "out", Path(self.out))
        if not self.scenes:
            raise SignnavError("give at least one scene file or folder of scenes")
        if self.split not in SPLITS:
            raise SignnavError(f"unknown split {self.split!r}; splits are {', '.join(SPLITS)}")
        check_seed(self.seed)
        if self.episodes is not None and (isinstance(self.episodes, bool) or self.episodes < 1):
            raise SignnavError(f"episodes must be an integer >= 1, got {self.episodes!r}")
        if (
            isinstance(self.workers, bool)
            or not isinstance(self.workers, int)
            or not 1 <= self.workers <= 256
        ):
            raise SignnavError(f"workers must be an integer in [1, 256], got {self.workers!r}")


class _Job(NamedTuple):
    index: int
    path: str
    out: str
    count: int
    split: str
    seed: int
    sampling: EpisodeSamplingConfig
    pictures: bool


def scene_files(sources: tuple[str, ...]) -> list[Path]:
    """The scene files named, folders expanded to the ``.json`` scene files they hold (sorted)."""
    files: list[Path] = []
    for source in sources:
        path = Path(source)
        if path.is_dir():
            found = sorted(p for p in path.glob("*.json") if _is_scene(p))
            if not found:
                raise SignnavError(f"{path}: the folder holds no signnav scene files (.json)")
            files.extend(found)
        elif path.is_file():
            files.append(path if path.suffix.lower() != ".glb" else path.with_suffix(".json"))
        else:
            raise SignnavError(f"{path}: no such scene file or folder")
    if len({p.resolve() for p in files}) != len(files):
        raise SignnavError("a scene is named twice")
    return files


def _is_scene(path: Path) -> bool:
    try:
        return read_json_object(path).get("format") == "signnav-scene"
    except SignnavError:
        return False


def build_from_scenes(config: ScenesBuildConfig) -> dict[str, Any]:
    """Build the dataset of ``config`` into ``config.out``; returns the manifest."""
    from signnav.datasets.build import assemble_manifest

    files = scene_files(config.scenes)
    counts = _spread(config.episodes or EPISODES_PER_SCENE * len(files), len(files))
    recipe = {
        "format": DATASET_FORMAT,
        "version": DATASET_VERSION,
        "scenes": [sha256_file(p) for p in files],
        "seed": int(config.seed),
        "episodes": counts,
        "split": config.split,
    }
    out = config.out
    prepare_build_folder(out, recipe, config.overwrite)
    write_json(
        out / "config.json",
        {**recipe, "scene_files": [p.name for p in files], "signnav_version": __version__},
    )
    jobs = [
        _Job(i, str(p), str(out), counts[i], config.split, int(config.seed), config.sampling, config.pictures)
        for i, p in enumerate(files)
    ]
    todo = [j for j in jobs if not (out / BUILD_DIR / f"scene-{j.index:03d}.json").exists()]
    run_jobs(_build_one, todo, config.workers, config.progress)
    records = [read_json_object(out / BUILD_DIR / f"scene-{j.index:03d}.json", "build record") for j in jobs]
    ids = [r["scene"]["id"] for r in records]
    if len(set(ids)) != len(ids):
        raise SignnavError(
            f"two scenes have the same id ({', '.join(sorted({i for i in ids if ids.count(i) > 1}))})"
        )
    labels = any(r["labels"] for r in records)
    manifest_recipe = {"preset": "scenes", "seed": int(config.seed), "scene_files": [p.name for p in files]}
    return assemble_manifest(out, records, manifest_recipe, labels)


def _spread(total: int, parts: int) -> list[int]:
    base, extra = divmod(total, parts)
    return [base + (1 if i < extra else 0) for i in range(parts)]


def _build_one(job: _Job) -> str:
    """One scene: load it, save it into the dataset, draw and measure its episodes, record it."""
    from signnav.scenes.io import load_scene, save_scene
    from signnav.signage.coverage import CoverageReport, path_coverage
    from signnav.signage.world import load_world, signs_have_labels

    scene = load_scene(job.path)
    try:
        world = load_world(scene)
    except ValueError as error:
        raise SignnavError(f"{job.path}: the scene cannot be used ({error})") from None
    labels = signs_have_labels(scene)
    out = Path(job.out)
    glb, semantics = save_scene(scene, out / "scenes", labels=labels)
    coverage, drawn, redrawn = CoverageReport(), CoverageReport(), [0]
    budget = REDRAW_BUDGET * job.count

    def signed(episode: Episode) -> bool:
        report = path_coverage(scene, world.grid, episode.reference_path, episode.goal.place)
        drawn.add(report)
        if report.covered == report.choices or redrawn[0] >= budget:
            coverage.add(report)
            return True
        redrawn[0] += 1
        return False

    episodes = _draw(world, scene.scene_id, job, signed)
    files = {str(p.relative_to(out)): sha256_file(p) for p in (glb, semantics)}
    if job.pictures:
        from signnav.viz.topdown import save_topdown

        picture = save_topdown(world, out / "pictures" / f"{scene.scene_id}.png", episodes=episodes[:6])
        files[str(picture.relative_to(out))] = sha256_file(picture)
    record = {
        "scene": {
            "id": scene.scene_id,
            "kind": scene.plan.kind,
            "split": job.split,
            "source": Path(job.path).name,
            "floor_area_m2": round(scene.plan.floor_area_m2, 1),
            "navigable_area_m2": round(world.grid.navigable_area_m2, 1),
            "decision_points": len(scene.decision_points),
            "sign_faces": len(scene.sign_faces),
            "places": len(scene.plan.places),
        },
        "labels": labels,
        "episodes": {job.split: [e.to_dict() for e in episodes]},
        "coverage": {
            "choices": coverage.choices,
            "covered": coverage.covered,
            "drawn_choices": drawn.choices,
            "drawn_covered": drawn.covered,
            "redrawn": redrawn[0],
            "failures": [{"scene_id": scene.scene_id, **f} for f in drawn.failures],
        },
        "files": files,
    }
    write_json(out / BUILD_DIR / f"scene-{job.index:03d}.json", record, indent=None)
    return scene.scene_id


def _draw(world, scene_id: str, job: _Job, accept) -> list[Episode]:
    from signnav.episodes.sampling import EpisodeSampler

    if len(world.scene.plan.places) < 2:
        raise SignnavError(
            f"{job.path}: the scene has {len(world.scene.plan.places)} place(s); episodes need 2"
        )
    key = int.from_bytes(hashlib.sha256(scene_id.encode()).digest()[:4], "little")
    rng = np.random.default_rng(np.random.SeedSequence([job.seed, 3, key]))
    sampler = EpisodeSampler(scene_id, world.scene.plan.places, world.grid, world.planner)
    try:
        return sampler.sample(job.count, job.sampling, rng, set(), accept=accept)
    except RuntimeError as error:
        raise SignnavError(f"{job.path}: {error}; ask for fewer episodes or shorter ones") from None
