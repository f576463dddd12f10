"""Verify a dataset: the checksum of every file, and that every episode can be done by the agent it was made
for."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from signnav.datasets.manifest import read_manifest
from signnav.episodes.format import SPLITS, episodes_path, read_episodes
from signnav.errors import SignnavError
from signnav.fileio import sha256_file


@dataclass
class CheckReport:
    """What ``signnav dataset check`` found."""

    manifest: dict[str, Any]
    files_checked: int = 0
    episodes_checked: int = 0
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def summary(self) -> str:
        m = self.manifest
        kinds = sorted({str(s.get("kind")) for s in m.get("scenes", []) if isinstance(s, dict)})
        coverage = m.get("signage_coverage", float("nan"))
        lines = [
            f"dataset: preset {m.get('preset')}, seed {m.get('seed')}, format version {m.get('version')}",
            f"scenes: {len(m.get('scenes', []))} ({', '.join(kinds)}), mean floor area "
            f"{m.get('mean_floor_area_m2')} m2, mean navigable area {m.get('mean_navigable_area_m2')} m2",
            "episodes: "
            + ", ".join(f"{k} {v}" for k, v in m.get("episodes", {}).items())
            + f"; mean reference path {m.get('mean_reference_length_m')} m",
            f"signage coverage: {100 * coverage:.2f}% of {m.get('signage_choices')} choices "
            f"({100 * m.get('signage_coverage_drawn', coverage):.2f}% of all drawn; "
            f"{m.get('episodes_redrawn_for_signage', 0)} episodes drawn again)",
            f"checked: {self.files_checked} files, {self.episodes_checked} episodes",
        ]
        lines.append("status: OK" if self.ok else f"status: {len(self.problems)} problem(s)")
        lines.extend(f"  - {p}" for p in self.problems[:20])
        return "\n".join(lines)


def check_dataset(root: str | Path, episodes_per_split: int | None = None) -> CheckReport:
    """Check files and episodes of a finished dataset; raises SignnavError if it is not one."""
    from signnav.scenes.io import load_scene
    from signnav.signage.world import load_world

    if episodes_per_split is not None and (isinstance(episodes_per_split, bool) or episodes_per_split < 1):
        raise SignnavError(f"episodes per split must be at least 1, got {episodes_per_split}")
    root = Path(root)
    report = CheckReport(read_manifest(root))
    files = _manifest_files(root, report.manifest)
    for name, digest in files.items():
        path = root / name
        if not path.is_file():
            report.problems.append(f"{name}: missing")
        elif sha256_file(path) != digest:
            report.problems.append(f"{name}: checksum differs from the manifest (changed or corrupt)")
        report.files_checked += 1
    if report.problems:
        return report
    worlds: dict[str, Any] = {}
    for split in SPLITS:
        episodes = read_episodes(episodes_path(root, split))
        expected = report.manifest["episodes"].get(split)
        if len(episodes) != expected:
            report.problems.append(f"{split}: {len(episodes)} episodes, the manifest says {expected}")
        for episode in episodes[:episodes_per_split]:
            if episode.scene_id not in worlds:
                try:
                    worlds[episode.scene_id] = load_world(
                        load_scene(root / "scenes" / f"{episode.scene_id}.json")
                    )
                except SignnavError as exc:
                    report.problems.append(str(exc))
                    worlds[episode.scene_id] = None
            world = worlds[episode.scene_id]
            if world is not None:
                report.problems.extend(
                    f"{split} episode {episode.episode_id}: {p}" for p in _episode_problems(world, episode)
                )
            report.episodes_checked += 1
    return report


def _episode_problems(world, episode) -> list[str]:
    grid, problems = world.grid, []
    start = np.asarray(episode.start_position[:2])
    goal = np.asarray(episode.goal.position[:2])
    path = episode.reference_path[:, :2]
    if not grid.is_navigable(start):
        problems.append("start is not in free space")
    if not grid.is_navigable(goal):
        problems.append("goal is not in free space")
    places = {p.name for p in world.scene.plan.places}
    if episode.goal.place not in places:
        problems.append(f"goal place {episode.goal.place!r} is not in the scene")
    if len(path) < 2 or np.linalg.norm(path[0] - start) > 0.05 or np.linalg.norm(path[-1] - goal) > 0.05:
        problems.append("reference path does not run from start to goal")
    elif not grid.segments_clear(path[:-1], path[1:]).all():
        problems.append(f"reference path comes closer to a wall than the agent radius {grid.agent_radius} m")
    # The navigable cells are one connected part, so a clear path between two navigable points proves reach.
    return problems


REQUIRED = {"preset": str, "seed": int, "scenes": list, "episodes": dict, "files": dict}


def _manifest_files(root: Path, manifest: dict[str, Any]) -> dict[str, str]:
    """The manifest's file checksums, after checking its fields; SignnavError for a malformed manifest or a
    path that leaves the dataset folder (a manifest is untrusted input)."""
    where = root / "manifest.json"
    for key, kind in REQUIRED.items():
        if key not in manifest:
            raise SignnavError(f"{where}: malformed manifest (no {key!r})")
        if not isinstance(manifest[key], kind) or isinstance(manifest[key], bool):
            raise SignnavError(f"{where}: malformed manifest ({key!r} must be a {kind.__name__})")
    top = root.resolve()
    for name, digest in manifest["files"].items():
        if not isinstance(digest, str):
            raise SignnavError(f"{where}: malformed manifest (the checksum of {name!r} is not a string)")
        target = (root / name).resolve()
        if Path(name).is_absolute() or (target != top and top not in target.parents):
            raise SignnavError(f"{where}: the manifest names {name!r}, outside the dataset folder; refused")
    return manifest["files"]
