"""scripts/table4.sh, the paper's Table IV: stage 1's two checkpoints, the shipped file and the rule agent on
the same episodes, run as a user runs it (here on the tiny dataset in place of lsi)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")  # the learning stage's extra; `checkpoint` comes from conftest.py

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "table4.sh"


def _table4(runs: Path, **env: str) -> subprocess.CompletedProcess:
    settings = {**os.environ, "RUNS": str(runs), "PYTHON": sys.executable, **env}
    return subprocess.run(["bash", str(SCRIPT)], capture_output=True, text=True, timeout=600, env=settings)


def test_table4_scores_both_stages_beside_the_shipped_file_and_the_rule_agent(
    tiny_dataset: Path, tmp_path: Path, checkpoint: Path
) -> None:
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "lsi").symlink_to(tiny_dataset)
    missing = _table4(runs)
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    assert missing.stderr.strip() == (
        f"table4: {runs}/start-small/teacher.safetensors is missing; run stage 1 of "
        "scripts/train_start_small.sh first"
    )
    (runs / "start-small").mkdir()
    for name in ("teacher", "dagger"):
        shutil.copy(checkpoint, runs / "start-small" / f"{name}.safetensors")
    done = _table4(runs, EPISODES="1", SPLITS="val_seen", WORKERS="1")
    assert done.returncode == 0, done.stderr
    table = (runs / "eval" / "table4" / "val_seen.md").read_text()
    assert done.stdout == table and not (runs / "eval" / "table4" / "val_seen.md.tmp").exists()
    rows = [line.split(" | ") for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    assert [row[0] for row in rows[:5]] == ["| agent", "| rule", "| teacher", "| dagger", "| shipped"]
    assert all(row[1] == "1" for row in rows[1:5])  # every run on the same one episode
    # The two copies of one checkpoint score the same on the same episode.
    assert rows[2][2:] == rows[3][2:]
