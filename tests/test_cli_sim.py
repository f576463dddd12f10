"""``signnav render episode`` and ``signnav bench sim`` as a user runs them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image

from signnav.cli import main


def test_render_episode_writes_a_video_of_the_whole_run(tiny_dataset: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "run.gif"
    code = main(
        [
            "render",
            "episode",
            "--data",
            str(tiny_dataset),
            "--split",
            "val_seen",
            "--episode",
            "0",
            "--agent",
            "oracle",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["success"] is True and summary["frames"] == summary["steps"] + 1
    video = Image.open(out)
    assert video.n_frames == summary["frames"]
    frame = np.asarray(video.convert("RGB"))
    assert frame.shape[0] >= 256 and frame.shape[1] >= 3 * 256  # RGB, depth and the map side by side
    assert not list(tmp_path.glob(".run*"))  # no temporary file left behind


def test_render_episode_bad_input_is_one_line(tiny_dataset: Path, tmp_path: Path, capsys) -> None:
    base = ["render", "episode", "--data", str(tiny_dataset), "--split", "val_seen"]
    assert main([*base, "--episode", "0", "--out", str(tmp_path / "x.avi")]) == 2
    assert ".mp4 or .gif" in capsys.readouterr().err
    assert main([*base, "--episode", "9999", "--out", str(tmp_path / "x.gif")]) == 2
    assert "no episode with id 9999" in capsys.readouterr().err
    assert main([*base, "--episode", "0", "--agent", "nobody", "--out", str(tmp_path / "x.gif")]) == 2
    assert "unknown agent" in capsys.readouterr().err
    assert main([*base, "--episode", "0", "--noise", "bogus", "--out", str(tmp_path / "x.gif")]) == 2
    assert "unknown noise profile 'bogus'" in capsys.readouterr().err
    assert not (tmp_path / "x.gif").exists()


def test_bench_sim_prints_the_figures(tiny_dataset: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "bench.json"
    code = main(["bench", "sim", "--data", str(tiny_dataset), "--seconds", "0.05", "--out", str(out)])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out.read_text())
    for key in (
        "fast_rgbd_fps_128",
        "fast_rgbd_fps_224",
        "mesh_rgbd_fps_128",
        "mesh_rgbd_fps_224",
        "env_steps_per_s_128",
        "batched_rgbd_fps_128_2cores",
        "floor_area_m2",
    ):
        assert key in printed
    for key in ("fast_rgbd_fps_128", "mesh_rgbd_fps_128", "env_steps_per_s_128"):
        assert printed[key] > 0
    assert printed["depth_agreement_1pct"] >= 0.99
