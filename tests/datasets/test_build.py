"""The dataset build and check, end to end on the tiny preset: what a user of ``signnav dataset`` relies
on."""

from __future__ import annotations

import gzip
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from signnav.datasets import BuildConfig, build_dataset, read_manifest
from signnav.datasets.check import check_dataset
from signnav.datasets.presets import PRESETS
from signnav.episodes.format import SPLITS, episodes_path, read_episodes
from signnav.errors import SignnavError

REQUIRED_KEYS = {
    "episode_id",
    "scene_id",
    "start_position",
    "start_heading",
    "goal",
    "reference_path",
    "geodesic_distance",
}


def test_layout_and_manifest(tiny_dataset: Path) -> None:
    manifest = read_manifest(tiny_dataset)
    preset = PRESETS["tiny"]
    assert manifest["preset"] == "tiny" and manifest["seed"] == 3
    assert manifest["episodes"] == preset.episodes
    assert {s["kind"] for s in manifest["scenes"]} == {"hospital", "airport", "office"}
    for scene in manifest["scenes"]:
        for key in ("id", "kind", "split", "floor_area_m2", "decision_points", "sign_faces", "places"):
            assert key in scene
        assert (tiny_dataset / "scenes" / f"{scene['id']}.glb").stat().st_size > 0
        assert (tiny_dataset / "scenes" / f"{scene['id']}.json").exists()
        assert (tiny_dataset / "pictures" / f"{scene['id']}.png").exists()
        assert scene["places"] >= 8 and scene["sign_faces"] > scene["places"]
    # Every kept episode is guided by the signs; what was drawn before that is reported beside it.
    assert manifest["signage_coverage"] == 1.0 and manifest["signage_choices"] > 0
    assert 0.0 < manifest["signage_coverage_drawn"] <= 1.0
    assert manifest["signage_choices_drawn"] >= manifest["signage_choices"]
    # An episode is drawn again exactly when the signs do not guide all of its choices.
    redrawn = manifest["episodes_redrawn_for_signage"]
    assert (redrawn > 0) == (manifest["signage_coverage_drawn"] < 1.0) == bool(manifest["coverage_failures"])
    assert not (tiny_dataset / ".build").exists()


def test_episode_files_are_vlnce_like(tiny_dataset: Path) -> None:
    manifest = read_manifest(tiny_dataset)
    unseen = {s["id"] for s in manifest["scenes"] if s["split"] == "val_unseen"}
    for split in SPLITS:
        with gzip.open(episodes_path(tiny_dataset, split), "rt") as f:
            raw = json.load(f)
        assert raw["episodes"], split
        for episode in raw["episodes"]:
            assert set(episode) >= REQUIRED_KEYS
            assert len(episode["start_position"]) == 3
            assert {"place", "position", "radius"} <= set(episode["goal"])
            assert all(len(p) == 3 for p in episode["reference_path"])
            assert (episode["scene_id"] in unseen) == (split == "val_unseen")
        ids = [e["episode_id"] for e in raw["episodes"]]
        assert len(set(ids)) == len(ids)


def test_val_seen_differs_from_train(tiny_dataset: Path) -> None:
    train = read_episodes(episodes_path(tiny_dataset, "train"))
    val_seen = read_episodes(episodes_path(tiny_dataset, "val_seen"))
    assert {e.scene_id for e in val_seen} <= {e.scene_id for e in train}
    pairs = {(e.scene_id, tuple(np.round(e.start_position, 2)), e.goal.place) for e in train}
    assert not any(
        (e.scene_id, tuple(np.round(e.start_position, 2)), e.goal.place) in pairs for e in val_seen
    )


def test_check_passes_on_a_fresh_build(tiny_dataset: Path) -> None:
    report = check_dataset(tiny_dataset)
    assert report.ok, report.problems
    assert report.episodes_checked == sum(PRESETS["tiny"].episodes.values())
    assert "status: OK" in report.summary()


def test_check_finds_a_changed_file(tiny_dataset: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(tiny_dataset, copy)
    scene = next((copy / "scenes").glob("*.json"))
    scene.write_bytes(scene.read_bytes().replace(b'"agent_radius"', b'"agent_radius" ', 1))
    report = check_dataset(copy)
    assert not report.ok
    assert any(scene.name in p and "checksum" in p for p in report.problems)


def test_same_seed_same_bytes_other_seed_other_buildings(tiny_dataset: Path, tmp_path: Path) -> None:
    again = tmp_path / "again"
    build_dataset(BuildConfig(preset="tiny", out=again, seed=3, progress=False, workers=2))
    assert sorted(_files(tiny_dataset)) == sorted(_files(again))
    for name in _files(tiny_dataset):
        assert (tiny_dataset / name).read_bytes() == (again / name).read_bytes(), name
    other = tmp_path / "other"
    build_dataset(BuildConfig(preset="tiny", out=other, seed=4, progress=False, pictures=False))
    for scene in read_manifest(tiny_dataset)["scenes"]:
        a = json.loads((tiny_dataset / "scenes" / f"{scene['id']}.json").read_text())["plan"]["free_space"]
        b = json.loads((other / "scenes" / f"{scene['id']}.json").read_text())["plan"]["free_space"]
        assert a != b


def test_unfinished_build_is_told_apart_and_resumes(tmp_path: Path, monkeypatch) -> None:
    out = tmp_path / "partial"
    import signnav.datasets.build as dataset

    real = dataset.build_scene_job
    calls: list[str] = []

    def stop_after_first(job):
        if calls:
            raise KeyboardInterrupt
        calls.append(real(job))
        return calls[-1]

    monkeypatch.setattr(dataset, "build_scene_job", stop_after_first)
    with pytest.raises(KeyboardInterrupt):
        build_dataset(BuildConfig(preset="tiny", out=out, seed=5, progress=False, pictures=False))
    assert not (out / "manifest.json").exists()
    with pytest.raises(SignnavError, match="unfinished"):
        check_dataset(out)
    monkeypatch.setattr(dataset, "build_scene_job", lambda job: calls.append(real(job)) or calls[-1])
    build_dataset(BuildConfig(preset="tiny", out=out, seed=5, progress=False, pictures=False))
    assert len(calls) == 3  # the first building was not built again
    assert check_dataset(out).ok


def test_refuses_a_folder_with_other_files(tmp_path: Path) -> None:
    out = tmp_path / "busy"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(SignnavError, match="already holds other files"):
        build_dataset(BuildConfig(preset="tiny", out=out, progress=False))
    assert sorted(os.listdir(out)) == ["notes.txt"]


def test_unknown_preset_names_the_presets(tmp_path: Path) -> None:
    with pytest.raises(SignnavError, match="unknown preset 'huge'.*lsi.*tiny"):
        build_dataset(BuildConfig(preset="huge", out=tmp_path / "x", progress=False))
    assert not (tmp_path / "x").exists()


def _files(root: Path) -> list[str]:
    return [str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()]
