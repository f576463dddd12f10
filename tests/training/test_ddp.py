"""``torchrun`` with two CPU processes (gloo) on the tiny dataset: the two replicas stay equal."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")  # the learning stage's extra

from tests.conftest import TINY_MODEL  # noqa: E402

RUN = [
    "train_episodes=6",
    "teacher_epochs=1",
    "dagger_iterations=0",
    "batch_frames=64",
    "max_len=24",
    "val_episodes=1",
    "bf16=false",
]


def test_two_replicas_stay_equal(tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "ddp"
    argv = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        "-m",
        "signnav.cli",
        "train",
        "--data",
        str(tiny_dataset),
        "--out",
        str(out),
        "--quiet",
        "--threads",
        "1",
        "--workers",
        "1",
    ]
    for item in RUN:
        argv += ["--set", item]
    for name, value in TINY_MODEL.items():
        argv += ["--model-set", f"{name}={json.dumps(value)}"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    digests = [json.loads((out / "replicas" / f"rank-{r}.json").read_text())["sha256"] for r in (0, 1)]
    assert digests[0] == digests[1]
    progress = json.loads((out / "progress.json").read_text())
    assert progress["updates"] >= 1 and progress["phase"] == 1
