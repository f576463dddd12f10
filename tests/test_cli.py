"""Smoke tests of every ``signnav`` subcommand, and the one-line errors a user's mistakes get."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from signnav.cli import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("signnav: error: ")
    return lines[0]


def write_map(folder: Path, *, resolution: float = 0.05, image: str = "map.pgm", free: bool = True) -> Path:
    """A small ROS map: two rooms joined by a corridor, free (254) inside occupied (0) walls."""
    folder.mkdir(parents=True, exist_ok=True)
    pixels = np.zeros((200, 300), dtype=np.uint8)
    if free:
        pixels[20:100, 20:120] = 254
        pixels[20:100, 180:280] = 254
        pixels[50:70, 120:180] = 254
        pixels[100:180, 60:80] = 254
    Image.fromarray(pixels).save(folder / image)
    yaml = folder / "map.yaml"
    yaml.write_text(
        f"image: {image}\nresolution: {resolution}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return yaml


def test_dataset_build_and_check(capsys, tmp_path: Path) -> None:
    out = tmp_path / "tiny"
    code, stdout, _ = run(
        capsys, "dataset", "build", "--preset", "tiny", "--out", str(out), "--quiet", "--workers", "1"
    )
    assert code == 0
    summary = json.loads(stdout)
    assert summary["preset"] == "tiny" and summary["scenes"] == 3
    code, stdout, _ = run(capsys, "dataset", "check", str(out))
    assert code == 0 and "status: OK" in stdout
    # A second build into the finished dataset is refused unless asked to overwrite.
    code, _, err = run(capsys, "dataset", "build", "--preset", "tiny", "--out", str(out), "--quiet")
    assert code == 2 and "overwrite" in one_line_error(err)


def test_dataset_check_of_a_folder_that_is_not_one(capsys, tmp_path: Path) -> None:
    code, _, err = run(capsys, "dataset", "check", str(tmp_path))
    assert code == 2 and "not a signnav dataset" in one_line_error(err)


def test_unknown_preset(capsys, tmp_path: Path) -> None:
    code, _, err = run(capsys, "dataset", "build", "--preset", "nope", "--out", str(tmp_path / "x"))
    assert code == 2 and "unknown preset" in one_line_error(err)
    assert not (tmp_path / "x").exists()


def test_scenes_generate_and_show(capsys, tmp_path: Path) -> None:
    code, stdout, _ = run(
        capsys,
        "scenes",
        "generate",
        "--kind",
        "office",
        "--area",
        "350",
        "--seed",
        "1",
        "--out",
        str(tmp_path),
    )
    assert code == 0
    summary = json.loads(stdout)
    scene_json = Path(summary["files"][1])
    assert scene_json.exists() and Path(summary["files"][0]).suffix == ".glb"
    assert summary["places"] >= 8 and summary["sign_faces"] > 0
    picture = tmp_path / "shown.png"
    code, _, _ = run(capsys, "scenes", "show", str(scene_json), "--out", str(picture), "--paths", "3")
    assert code == 0 and Image.open(picture).size[0] > 200


def test_scenes_generate_bad_area(capsys, tmp_path: Path) -> None:
    code, _, err = run(
        capsys, "scenes", "generate", "--kind", "hospital", "--area", "50", "--out", str(tmp_path / "o")
    )
    assert code == 2 and "target_area_m2" in one_line_error(err)
    assert not (tmp_path / "o").exists()


def test_import_map(capsys, tmp_path: Path) -> None:
    yaml = write_map(tmp_path / "map")
    code, stdout, _ = run(capsys, "scenes", "import-map", str(yaml), "--out", str(tmp_path / "scene"))
    assert code == 0, stdout
    summary = json.loads(stdout)
    assert summary["kind"] == "imported" and 0.0 <= summary["signage_coverage"] <= 1.0
    assert all(Path(f).exists() for f in summary["files"])


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("corrupt image", "image"),
        ("missing keys", "resolution"),
        ("zero resolution", "resolution"),
        ("no free space", "free"),
    ],
)
def test_import_map_bad_input(capsys, tmp_path: Path, case: str, expected: str) -> None:
    folder = tmp_path / "map"
    if case == "corrupt image":
        yaml = write_map(folder)
        (folder / "map.pgm").write_bytes(b"P5\n300 200\n255\n" + b"\x00" * 10)
    elif case == "missing keys":
        yaml = write_map(folder)
        yaml.write_text("image: map.pgm\norigin: [0, 0, 0]\n")
    elif case == "zero resolution":
        yaml = write_map(folder, resolution=0.0)
    else:
        yaml = write_map(folder, free=False)
    out = tmp_path / "scene"
    code, _, err = run(capsys, "scenes", "import-map", str(yaml), "--out", str(out))
    assert code == 2
    assert expected in one_line_error(err).lower()
    assert not out.exists()


def test_console_script_prints_no_traceback(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "signnav.cli", "dataset", "check", str(tmp_path / "missing")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and "no such dataset folder" in result.stderr


def test_import_map_threshold_override(capsys, tmp_path: Path) -> None:
    # Unknown grey (205) around the rooms: p = 50/255 = 0.196, unknown under free_thresh 0.196, free
    # under 0.25.
    folder = tmp_path / "map"
    yaml = write_map(folder)
    pixels = np.asarray(Image.open(folder / "map.pgm")).copy()
    pixels[pixels == 0] = 205
    pixels[15:185, 15:285][pixels[15:185, 15:285] == 205] = 0  # walls stay occupied around the building
    pixels[40:80, 15:20] = 205  # an unknown gap in the west wall joins the grey ring to the first room
    Image.fromarray(pixels).save(folder / "map.pgm")
    code, stdout, _ = run(capsys, "scenes", "import-map", str(yaml), "--out", str(tmp_path / "a"))
    assert code == 0
    plain = json.loads(stdout)["floor_area_m2"]
    code, stdout, _ = run(
        capsys, "scenes", "import-map", str(yaml), "--free-thresh", "0.25", "--out", str(tmp_path / "b")
    )
    assert code == 0
    # Read as free, the grey ring joins the building: more floor.
    assert json.loads(stdout)["floor_area_m2"] > plain + 20.0


def test_dataset_build_with_labels(capsys, tmp_path: Path) -> None:
    out = tmp_path / "labelled"
    code, stdout, _ = run(
        capsys,
        "dataset",
        "build",
        "--preset",
        "tiny",
        "--out",
        str(out),
        "--quiet",
        "--workers",
        "1",
        "--labels",
        "--no-pictures",
    )
    assert code == 0 and json.loads(stdout)["labels"] is True
    scene = json.loads(next((out / "scenes").glob("*.json")).read_text())
    # Faces that carry names are sized for text, wider than arrow-only faces.
    assert min(f["width"] for f in scene["sign_faces"] if f["mount"] == "wall") > 0.5
    assert not (out / "pictures").exists()


def test_sigterm_stops_a_command_with_one_line_saying_how_to_resume(
    capsys, monkeypatch, tiny_dataset: Path, tmp_path: Path
) -> None:
    import os
    import signal

    import signnav.evaluation

    def evaluate(config):  # a long job that the scheduler stops part way
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("SIGTERM did not stop the command")

    before = signal.getsignal(signal.SIGTERM)
    monkeypatch.setattr(signnav.evaluation, "evaluate", evaluate)
    argv = [
        "eval",
        "--agent",
        "rule",
        "--data",
        str(tiny_dataset),
        "--split",
        "val_seen",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 143
    assert capsys.readouterr().err == "signnav: stopped (SIGTERM); run the same command again to resume\n"
    assert signal.getsignal(signal.SIGTERM) is before  # the process's own handler is back
