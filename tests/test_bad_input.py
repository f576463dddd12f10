"""Bad input, as a careless user or a malicious file would give it: one clear line naming the problem,
exit status 2, nothing half-written, nothing of the user's deleted or overwritten."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from signnav.cli import main
from signnav.env.signnav_env import SignNavEnv
from signnav.errors import SignnavError


def fails(capsys, *argv: str, expected: str) -> None:
    code = main(list(argv))
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert "\n" not in err and "Traceback" not in err and err.startswith("signnav: error: ")
    assert expected in err, err


def _map(folder: Path) -> Path:
    from tests.test_cli import write_map

    return write_map(folder)


@pytest.mark.parametrize(
    "argv",
    [
        ["dataset", "build", "--preset", "tiny", "--out", "{tmp}/d"],
        ["scenes", "generate", "--kind", "office", "--area", "300", "--out", "{tmp}/s"],
        ["scenes", "import-map", "{map}", "--out", "{tmp}/m"],
        ["scenes", "show", "{scene}", "--out", "{tmp}/x.png"],
        ["eval", "--agent", "rule", "--data", "{data}", "--split", "val_seen", "--out", "{tmp}/e"],
    ],
)
def test_a_negative_seed_is_refused_before_anything_is_written(capsys, tmp_path, tiny_dataset, argv) -> None:
    scene = next((tiny_dataset / "scenes").glob("*.json"))
    values = {
        "tmp": str(tmp_path),
        "data": str(tiny_dataset),
        "scene": str(scene),
        "map": str(_map(tmp_path / "map")),
    }
    argv = [a.format(**values) for a in argv]
    extra = ["--quiet"] if argv[0] in ("dataset", "eval") else []
    fails(capsys, *argv, "--seed", "-1", *extra, expected="seed must be an integer")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map"]


def test_an_output_folder_that_cannot_be_made(capsys, tmp_path) -> None:
    fails(capsys, "dataset", "build", "--preset", "tiny", "--out", "/proc/x", "--quiet", expected="/proc/x")
    (tmp_path / "a_file").write_text("mine")
    fails(
        capsys,
        "dataset",
        "build",
        "--preset",
        "tiny",
        "--out",
        str(tmp_path / "a_file" / "sub"),
        "--quiet",
        expected="a file is in the way",
    )
    assert (tmp_path / "a_file").read_text() == "mine"


def test_a_corrupt_build_state_and_another_seed_are_named(capsys, tmp_path) -> None:
    out = tmp_path / "d"
    (out / ".build").mkdir(parents=True)
    (out / ".build" / "state.json").write_text('{"format": "signnav-dataset", "pres')
    fails(capsys, "dataset", "build", "--preset", "tiny", "--out", str(out), "--quiet", expected="corrupt")
    state = {"format": "signnav-dataset", "preset": "tiny", "seed": 7, "version": 1, "labels": False}
    (out / ".build" / "state.json").write_text(json.dumps(state))
    fails(
        capsys,
        "dataset",
        "build",
        "--preset",
        "tiny",
        "--out",
        str(out),
        "--quiet",
        expected="an unfinished build of preset tiny, seed 7",
    )


def test_a_symlinked_output_folder_is_not_emptied(capsys, tmp_path) -> None:
    target = tmp_path / "precious"
    target.mkdir()
    (target / "thesis.tex").write_text("years of work")
    link = tmp_path / "link"
    link.symlink_to(target)
    fails(
        capsys,
        "dataset",
        "build",
        "--preset",
        "tiny",
        "--out",
        str(link),
        "--overwrite",
        "--quiet",
        expected="symbolic link",
    )
    assert (target / "thesis.tex").read_text() == "years of work"


@pytest.fixture
def dataset_copy(tiny_dataset, tmp_path) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(tiny_dataset, copy)
    return copy


def _edit_manifest(root: Path, **changes) -> None:
    manifest = json.loads((root / "manifest.json").read_text())
    for key, value in changes.items():
        if value is ...:
            manifest.pop(key)
        else:
            manifest[key] = value
    (root / "manifest.json").write_text(json.dumps(manifest))


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        ({"version": "abc"}, "bad dataset format version 'abc'"),
        ({"preset": ...}, "no 'preset'"),
        ({"files": ["a", "b"]}, "'files' must be a dict"),
        ({"files": {"/dev/zero": "00"}}, "outside the dataset folder"),
        ({"files": {"../../../../etc/passwd": "00"}}, "outside the dataset folder"),
    ],
)
def test_dataset_check_of_a_malformed_or_malicious_manifest(capsys, dataset_copy, changes, expected) -> None:
    _edit_manifest(dataset_copy, **changes)
    fails(capsys, "dataset", "check", str(dataset_copy), expected=expected)


def test_dataset_check_needs_a_positive_episode_count(capsys, tiny_dataset) -> None:
    fails(capsys, "dataset", "check", str(tiny_dataset), "--episodes", "-1", expected="at least 1")


def _eval(tiny_dataset: Path, out: Path, *extra: str) -> list[str]:
    return [
        "eval",
        "--agent",
        "oracle",
        "--data",
        str(tiny_dataset),
        "--split",
        "val_seen",
        "--out",
        str(out),
        "--episodes",
        "2",
        "--pictures",
        "0",
        "--quiet",
        *extra,
    ]


def test_eval_refuses_a_users_folder_and_the_dataset_folder(capsys, tiny_dataset, tmp_path) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.md").write_text("my report")
    (mine / "summary.json").write_text('{"mine": true}')
    fails(capsys, *_eval(tiny_dataset, mine), expected="not an evaluation")
    assert (mine / "report.md").read_text() == "my report"
    before = sorted(p.name for p in tiny_dataset.iterdir())
    fails(capsys, *_eval(tiny_dataset, tiny_dataset), expected="is a dataset folder")
    fails(capsys, *_eval(tiny_dataset, tiny_dataset), "--overwrite", expected="is a dataset folder")
    assert sorted(p.name for p in tiny_dataset.iterdir()) == before


def test_eval_resumes_over_records_that_lack_fields_and_refuses_a_bad_run_file(
    capsys, tiny_dataset, tmp_path
) -> None:
    out = tmp_path / "e"
    assert main(_eval(tiny_dataset, out)) == 0
    capsys.readouterr()
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text(lines[0] + "\n" + json.dumps({"episode_id": 99}) + "\n")
    assert main(_eval(tiny_dataset, out)) == 0  # the incomplete record runs again
    capsys.readouterr()
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 2
    (out / "run.json").write_text("[1, 2]")
    fails(capsys, *_eval(tiny_dataset, out), expected="run file")


def test_render_to_a_folder_named_like_a_video(capsys, tiny_dataset, tmp_path) -> None:
    folder = tmp_path / "x.gif"
    folder.mkdir()
    fails(
        capsys,
        "render",
        "episode",
        "--data",
        str(tiny_dataset),
        "--split",
        "val_seen",
        "--episode",
        "0",
        "--out",
        str(folder),
        expected="is a folder",
    )


@pytest.mark.parametrize("action", ["1", 1.0, True, None, [1], 4, -1])
def test_env_step_takes_only_elements_of_discrete_4(tiny_dataset, action) -> None:
    env = SignNavEnv(tiny_dataset, split="val_seen")
    env.reset(seed=0)
    with pytest.raises(SignnavError, match="action must be one of"):
        env.step(action)


def test_import_map_messages_speak_of_the_robot_and_the_places_file(capsys, tmp_path) -> None:
    yaml = _map(tmp_path / "map")
    fails(
        capsys,
        "scenes",
        "import-map",
        str(yaml),
        "--agent-radius",
        "5",
        "--out",
        str(tmp_path / "o"),
        expected="the agent radius must be in [0.05, 1] m, got 5",
    )
    places = tmp_path / "places.yaml"
    places.write_text("places:\n  - {name: Kitchen, x: 3.0, y: 7.0}\n")
    fails(
        capsys,
        "scenes",
        "import-map",
        str(yaml),
        "--places",
        str(places),
        "--out",
        str(tmp_path / "o"),
        expected="names 1 usable place(s)",
    )
    assert not (tmp_path / "o").exists()
