"""scripts/train_start_small.sh, the shipped checkpoint's recipe: a stage-1 file named with INIT that is not
there stops the script before it trains or builds anything."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "train_start_small.sh"


def test_a_missing_init_file_is_one_line_and_exit_2(tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    init = tmp_path / "nowhere.safetensors"
    env = {**os.environ, "RUNS": str(runs), "INIT": str(init), "DATA": str(tmp_path / "lsi")}
    result = subprocess.run(["bash", str(SCRIPT)], capture_output=True, text=True, timeout=60, env=env)
    assert result.returncode == 2
    assert result.stderr.strip() == f"train_start_small: INIT={init} is not a file"
    assert not runs.exists() and not (tmp_path / "lsi").exists()  # nothing trained, no dataset built
