"""``dataset build --scenes``: a dataset from a user's own scenes, in the format of every dataset."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from signnav.cli import main
from signnav.datasets.check import check_dataset
from signnav.datasets.from_scenes import ScenesBuildConfig, build_from_scenes
from signnav.datasets.scenes import generate_scene
from signnav.episodes.format import episodes_path, read_episodes
from signnav.errors import SignnavError


@pytest.fixture(scope="module")
def scene_folder(tmp_path_factory) -> Path:
    """Two small procedural buildings saved as ``scenes generate`` saves them."""
    folder = tmp_path_factory.mktemp("mine")
    generate_scene("office", 320.0, 1, folder)
    generate_scene("hospital", 320.0, 2, folder)
    return folder


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_a_folder_of_scenes_becomes_a_val_unseen_dataset(scene_folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "data"
    manifest = build_from_scenes(
        ScenesBuildConfig(scenes=(str(scene_folder),), out=out, episodes=9, progress=False)
    )
    assert manifest["episodes"] == {"train": 0, "val_seen": 0, "val_unseen": 9}
    assert sorted(s["id"] for s in manifest["scenes"]) == ["hospital-s2", "office-s1"]
    episodes = read_episodes(episodes_path(out, "val_unseen"))
    assert [e.episode_id for e in episodes] == list(range(9))
    assert sorted({e.scene_id for e in episodes}) == ["hospital-s2", "office-s1"]
    # The lsi preset's lengths by default: geodesic distances of 4 to 15 m.
    assert all(3.5 <= e.geodesic_distance <= 15.5 for e in episodes)
    assert 0.9 <= manifest["signage_coverage"] <= 1.0 and manifest["signage_choices"] > 0
    report = check_dataset(out)
    assert report.ok, report.problems
    again = tmp_path / "again"
    build_from_scenes(ScenesBuildConfig(scenes=(str(scene_folder),), out=again, episodes=9, progress=False))
    assert _files(out) == _files(again)  # the same seed gives the same bytes
    other = tmp_path / "other"
    build_from_scenes(
        ScenesBuildConfig(scenes=(str(scene_folder),), out=other, episodes=9, seed=1, progress=False)
    )
    first = read_episodes(episodes_path(other, "val_unseen"))
    assert [e.start_position for e in first] != [e.start_position for e in episodes]


def test_the_split_can_be_chosen_and_the_cli_builds_it(scene_folder: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "train"
    scene = str(scene_folder / "office-s1.json")
    code = main(
        [
            "dataset",
            "build",
            "--scenes",
            scene,
            "--out",
            str(out),
            "--episodes",
            "4",
            "--split",
            "train",
            "--quiet",
            "--no-pictures",
        ]
    )
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["episodes"] == {"train": 4, "val_seen": 0, "val_unseen": 0}
    assert len(read_episodes(episodes_path(out, "train"))) == 4


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--scenes", "nowhere.json"], "no such scene file or folder"),
        (["--scenes", "{folder}/office-s1.json", "--episodes", "0"], "episodes must be an integer >= 1"),
        (["--scenes", "{folder}/office-s1.json", "--split", "test"], "unknown split 'test'"),
        (["--scenes", "{folder}/office-s1.json", "{folder}/office-s1.json"], "named twice"),
        (["--preset", "tiny", "--episodes", "5"], "go with --scenes"),
        (["--scenes", "{folder}/office-s1.json", "--seed", "-1"], "seed must be an integer"),
    ],
)
def test_bad_input_is_one_line(scene_folder: Path, tmp_path: Path, capsys, argv, expected) -> None:
    argv = [a.replace("{folder}", str(scene_folder)) for a in argv]
    out = tmp_path / "x"
    code = main(["dataset", "build", *argv, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and expected in err and "\n" not in err
    assert not out.exists()  # nothing half-written


def test_a_folder_without_scenes_is_refused(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(SignnavError, match="no signnav scene files"):
        build_from_scenes(
            ScenesBuildConfig(scenes=(str(tmp_path / "empty"),), out=tmp_path / "o", progress=False)
        )
