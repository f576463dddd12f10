"""scripts/table4.sh, the paper's Table IV: stage 1's two checkpoints, the shipped file and the rule agent on
the same episodes, run as a user runs it (here on the tiny dataset in place of lsi)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")  # the learning stage's extra; `checkpoint` comes from conftest.py

from signnav.training.config import TrainConfig  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "table4.sh"


def _table4(runs: Path, **env: str) -> subprocess.CompletedProcess:
    settings = {**os.environ, "RUNS": str(runs), "PYTHON": sys.executable, **env}
    return subprocess.run(["bash", str(SCRIPT)], capture_output=True, text=True, timeout=600, env=settings)


def _rows(table: str) -> list[list[str]]:
    """The cells of every Markdown table row in ``table``, header rows included."""
    return [line.split(" | ") for line in table.splitlines() if line.startswith("| ") and "---" not in line]


def test_table4_scores_both_stages_beside_the_shipped_file_and_the_rule_agent(
    tiny_dataset: Path, tmp_path: Path, checkpoint: Path
) -> None:
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "lsi").symlink_to(tiny_dataset)
    missing = _table4(runs)
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    assert missing.stderr.strip() == (
        f"table4: {runs}/start-small/config.json is missing; run stage 1 of "
        "scripts/train_start_small.sh first"
    )
    stage1 = runs / "start-small"
    stage1.mkdir()
    config = TrainConfig(data=str(runs / "lsi"), out=str(stage1), teacher_epochs=1, dagger_iterations=1)
    (stage1 / "config.json").write_text(json.dumps({"config": config.to_dict()}))
    (stage1 / "progress.json").write_text(json.dumps({"phase": 1}))  # teacher forcing done, DAgger not
    for name in ("teacher", "dagger"):
        shutil.copy(checkpoint, stage1 / f"{name}.safetensors")
    unfinished = _table4(runs)
    assert unfinished.returncode == 1 and unfinished.stderr.strip() == (
        f"table4: {stage1} has finished 1 of its 2 phases; run stage 1 of scripts/train_start_small.sh again "
        "to finish it"
    )
    best = {"best_teacher": {"phase": "teacher-e0"}, "best_dagger": {"phase": "dagger-1-e0"}}
    (stage1 / "progress.json").write_text(json.dumps({"phase": 2, **best}))
    done = _table4(runs, EPISODES="1", SPLITS="val_seen", WORKERS="1")
    assert done.returncode == 0, done.stderr
    table = (runs / "eval" / "table4" / "val_seen.md").read_text()
    assert done.stdout == table and not (runs / "eval" / "table4" / "val_seen.md.tmp").exists()
    rows = _rows(table)
    assert [row[0] for row in rows[:5]] == ["| agent", "| rule", "| teacher-e0", "| dagger-1-e0", "| shipped"]
    assert all(row[1] == "1" for row in rows[1:5])  # every run on the same one episode
    # The two copies of one checkpoint score the same on the same episode: the runs are deterministic.
    assert rows[2][2:] == rows[3][2:]
    # Weights rewritten since (a training run's checkpoint) are not read back as the old run's episodes.
    shutil.copy(
        SCRIPT.parents[1] / "src" / "signnav" / "checkpoints" / "start-small.safetensors",
        stage1 / "dagger.safetensors",
    )
    changed = _table4(runs, EPISODES="1", SPLITS="val_seen", WORKERS="1")
    assert changed.returncode != 0 and "the file has changed since" in changed.stderr.strip().splitlines()[-1]
    assert "Traceback" not in changed.stderr
    # A run given more DAgger iterations names its new best: it is scored beside the old one's folder.
    best["best_dagger"] = {"phase": "dagger-3-e0"}
    (stage1 / "progress.json").write_text(json.dumps({"phase": 4, **best}))
    config = TrainConfig(data=str(runs / "lsi"), out=str(stage1), teacher_epochs=1, dagger_iterations=3)
    (stage1 / "config.json").write_text(json.dumps({"config": config.to_dict()}))
    extended = _table4(runs, EPISODES="1", SPLITS="val_seen", WORKERS="1")
    assert extended.returncode == 0, extended.stderr
    assert [row[0] for row in _rows(extended.stdout)][2:4] == ["| teacher-e0", "| dagger-3-e0"]
    assert (runs / "eval" / "table4" / "val_seen" / "dagger-1-e0" / "summary.json").is_file()
    # A run made before progress.json named its best phases: the rows fall back to the files' names.
    (stage1 / "progress.json").write_text(json.dumps({"phase": 4}))
    older = _table4(runs, EPISODES="1", SPLITS="val_seen", WORKERS="1")
    assert older.returncode == 0, older.stderr
    assert [row[0] for row in _rows(older.stdout)][2:4] == ["| teacher", "| dagger"]
    assert (runs / "eval" / "table4" / "val_seen" / "teacher" / "summary.json").is_file()
    # A phase chosen elsewhere (on more val_seen episodes) takes the DAgger row under its own name.
    picked = _table4(runs, EPISODES="1", SPLITS="val_seen", WORKERS="1", DAGGER=f"dagger-6-e0={checkpoint}")
    assert picked.returncode == 0, picked.stderr
    assert [row[0] for row in _rows(picked.stdout)][2:4] == ["| teacher", "| dagger-6-e0"]
    assert (runs / "eval" / "table4" / "val_seen" / "dagger-6-e0" / "summary.json").is_file()
    for given in ("dagger-6-e0", f"dagger-6-e0={tmp_path / 'nowhere.safetensors'}"):
        wrong = _table4(runs, EPISODES="1", SPLITS="val_seen", WORKERS="1", DAGGER=given)
        assert wrong.returncode == 2
        assert wrong.stderr.strip() == f"table4: DAGGER={given} must be NAME=PATH naming a checkpoint file"
