"""Bad input, as a careless user or a malicious file would give it: one clear line naming the problem,
exit status 2, nothing half-written, nothing of the user's deleted or overwritten."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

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


@pytest.mark.parametrize(
    ("option", "expected"),
    [
        ("stop_radius=true", "rule agent: RuleAgentConfig.stop_radius must be a number"),
        ("stop_radius=-1", "RuleAgentConfig.stop_radius must be a number >= 0"),
        ("give_up_steps=2.5", "give_up_steps must be a whole number"),
        ("no_such_option=1", "no_such_option"),
    ],
)
def test_eval_names_a_bad_option_of_the_rule_agent(capsys, tiny_dataset, tmp_path, option, expected) -> None:
    argv = _eval(tiny_dataset, tmp_path / "e")
    argv[argv.index("oracle")] = "rule"
    fails(capsys, *argv, "--agent-set", option, expected=expected)
    assert not (tmp_path / "e").exists()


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


def _map_server_map(folder: Path, pixels: np.ndarray, image: str, **keys: object) -> Path:
    """``pixels`` saved as ``image`` in ``folder``, with a map.yaml naming it; ``keys`` replace the YAML's."""
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(pixels).save(folder / image)
    doc = {"image": image, "resolution": 0.05, "origin": "[0.0, 0.0, 0.0]", "negate": 0}
    doc |= {"occupied_thresh": 0.65, "free_thresh": 0.196, **keys}
    yaml = folder / "map.yaml"
    yaml.write_text("".join(f"{key}: {value}\n" for key, value in doc.items()))
    return yaml


def _import_fails(capsys, tmp_path: Path, yaml: Path, *flags: str, expected: str) -> None:
    """One line, exit 2, within a few seconds, and no output: not a new folder, nothing of the user's gone."""
    mine = tmp_path / "mine"
    mine.mkdir(exist_ok=True)
    (mine / "notes.txt").write_text("mine")
    started = time.perf_counter()
    for out in (tmp_path / "new", mine):
        fails(capsys, "scenes", "import-map", str(yaml), "--out", str(out), *flags, expected=expected)
    assert time.perf_counter() - started < 20.0
    assert not (tmp_path / "new").exists() and sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


def _rooms(folder: Path) -> np.ndarray:
    """The 300 x 200 pixels of ``write_map``: two rooms and a corridor, 15 x 10 m at 5 cm."""
    with Image.open(_map(folder).with_suffix(".pgm")) as image:
        return np.asarray(image)


@pytest.mark.parametrize(
    ("resolution", "expected"),
    [
        ("5", "resolution must be between 0.005 and 1 m per pixel (real maps use 0.025 to 0.1), got 5"),
        ("1000", "resolution must be between 0.005 and 1 m per pixel (real maps use 0.025 to 0.1), got 1000"),
    ],
)
def test_import_map_with_a_resolution_off_by_orders_of_magnitude(
    capsys, tmp_path, resolution, expected
) -> None:
    # 160 x 120 pixels: at 5 m a pixel, 800 x 600 m to resample at 5 cm (9 GB and more); at 1000 m, 4 TiB.
    pixels = np.zeros((120, 160), dtype=np.uint8)
    pixels[10:110, 10:150] = 254
    yaml = _map_server_map(tmp_path / "map", pixels, "map.pgm", resolution=resolution)
    _import_fails(capsys, tmp_path, yaml, expected=expected)


def test_import_map_with_an_origin_out_of_this_world(capsys, tmp_path) -> None:
    pixels = _rooms(tmp_path / "rooms")
    yaml = _map_server_map(tmp_path / "map", pixels, "map.pgm", origin="[1.0e+300, 1.0e+300, 0]")
    _import_fails(capsys, tmp_path, yaml, expected="origin x and y must be within 100000 m of 0")


def test_import_map_whose_free_space_is_larger_than_the_area_bound(capsys, tmp_path) -> None:
    # 600 x 500 pixels at 1 m: 300,000 m2, over the default 250,000 m2.
    pixels = np.zeros((500, 600), dtype=np.uint8)
    pixels[1:-1, 1:-1] = 254
    yaml = _map_server_map(tmp_path / "map", pixels, "map.png", resolution=1.0)
    _import_fails(
        capsys,
        tmp_path,
        yaml,
        expected="the map's free space spans 598 x 498 m (297,804 m2), more than the 250,000 m2 allowed; "
        "check its resolution (1 m per pixel) or raise the bound with --max-map-area-m2",
    )


@pytest.fixture(scope="module")
def huge_png_map(tmp_path_factory) -> Path:
    """A 12000 x 12000 PNG of 170 KB: unknown grey, and the rooms of ``write_map`` (15 x 10 m) in the
    middle."""
    folder = tmp_path_factory.mktemp("huge")
    pixels = np.full((12000, 12000), 205, dtype=np.uint8)
    pixels[5000:5200, 5000:5300] = _rooms(folder / "rooms")
    return _map_server_map(folder / "map", pixels, "map.png")


def test_import_map_of_a_huge_image_is_refused_from_its_header(capsys, tmp_path, huge_png_map) -> None:
    assert (huge_png_map.parent / "map.png").stat().st_size < 200_000
    _import_fails(
        capsys,
        tmp_path,
        huge_png_map,
        expected="the map image map.png is 12000 x 12000 pixels (144 Mpx), more than the 100000000 (100 Mpx) "
        "allowed; raise it with --max-map-pixels",
    )


def test_import_map_of_a_huge_image_with_the_bound_raised_costs_its_free_area(capsys, tmp_path, huge_png_map):
    started = time.perf_counter()
    code = main(
        [
            "scenes",
            "import-map",
            str(huge_png_map),
            "--out",
            str(tmp_path / "s"),
            "--max-map-pixels",
            "150000000",
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    # 8 s here, of which 3 s go to the image: the rooms alone take 5 s.
    assert time.perf_counter() - started < 60.0
    summary = json.loads(out)
    assert summary["places"] == 2 and 40.0 < summary["floor_area_m2"] < 55.0
    scene = json.loads((tmp_path / "s" / "map.json").read_text())
    assert scene["plan"]["metadata"]["image_shape"] == [12000, 12000]


@pytest.mark.parametrize(
    ("flag", "value", "expected"),
    [
        ("--max-map-pixels", "0", "max_map_pixels must be at least 1, got 0"),
        ("--max-map-area-m2", "-5", "max_map_area_m2 must be positive, got -5"),
        ("--max-map-area-m2", "nan", "max_map_area_m2 must be a finite number, got nan"),
    ],
)
def test_import_map_bounds_must_be_positive(capsys, tmp_path, flag, value, expected) -> None:
    _import_fails(capsys, tmp_path, _map(tmp_path / "map"), flag, value, expected=expected)
