"""The comparison scripts of benchmarks/ run end to end on the tiny dataset, as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")  # the learning stage's extra; `checkpoint` comes from conftest.py

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def _script(name: str, *args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, str(BENCHMARKS / name), *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=600)


def test_start_vs_rule_tables_every_run_on_the_same_episodes_and_resumes(
    tiny_dataset: Path, tmp_path: Path, checkpoint: Path
) -> None:
    args = [
        "--data", str(tiny_dataset), "--split", "val_seen", "--episodes", "2", "--workers", "1",
        "--start", f"plain={checkpoint}", "--start", f"mirror={checkpoint}",
        "--agent-set", "mirror:mirror=true", "--agent-set", "plain:look_for_sign=false",
        "--out", str(tmp_path / "eval"),
    ]  # fmt: skip
    done = _script("start_vs_rule.py", *args)
    assert done.returncode == 0, done.stderr
    table, by_kind = done.stdout.split("\n\n")[1:3]
    rows = [line for line in table.splitlines() if "---" not in line]
    assert [row.split(" | ")[0] for row in rows] == ["| agent", "| rule", "| plain", "| mirror"]
    assert all(row.split(" | ")[1] == "2" for row in rows[1:])  # every run on the 2 episodes
    # The tiny preset's val_seen spreads the 2 episodes over its two seen buildings, of two kinds.
    kinds = [line.split(" | ") for line in by_kind.splitlines()[2:]]
    assert len(kinds) == 2 and all(row[1] == "1" and len(row) == 5 for row in kinds)
    # Then each START run against the rule agent, paired by episode (signnav compare's table).
    paired = done.stdout.split("paired against `rule`")[1]
    mcnemar = paired.split("McNemar z")[1].splitlines()[2:4]
    assert [row.split(" | ")[0] for row in mcnemar] == ["| plain", "| mirror"]
    runs = [json.loads(line) for line in done.stderr.splitlines() if line.startswith("{")]
    assert [run["name"] for run in runs] == ["rule", "plain", "mirror"]
    assert runs[2]["options"] == ["mirror=true"]
    folder = tmp_path / "eval" / "val_seen"
    written = [folder / name / "episodes.jsonl" for name in ("rule", "plain", "mirror")]
    records = [path.read_bytes() for path in written]
    # Run again on the same folder: the finished runs are taken up and give the same table and records.
    again = _script("start_vs_rule.py", *args)
    assert again.returncode == 0, again.stderr
    assert again.stdout == done.stdout and "different machines" not in done.stdout
    assert [path.read_bytes() for path in written] == records
    # A run made on another machine is read back beside them: the table says which ran where.
    run_file = folder / "mirror" / "run.json"
    run = json.loads(run_file.read_text())
    run_file.write_text(json.dumps(dict(run, machines=[dict(run["machines"][0], cpu="another CPU")])))
    moved = _script("start_vs_rule.py", *args)
    assert moved.returncode == 0, moved.stderr
    note = moved.stdout.split("The runs ran on different machines")[1].splitlines()[1:]
    assert [line.split(":")[0] for line in note] == ["- rule", "- plain", "- mirror"]
    assert note[2].startswith("- mirror: another CPU ") and "another CPU" not in note[0] + note[1]
    assert "The runs ran on different machines" in moved.stdout


def test_start_vs_rule_refuses_an_option_for_a_run_it_does_not_have(tiny_dataset: Path, tmp_path: Path):
    done = _script(
        "start_vs_rule.py", "--data", str(tiny_dataset), "--agent-set", "nobody:mirror=true",
        "--out", str(tmp_path / "eval"),
    )  # fmt: skip
    assert done.returncode == 2
    assert "NAME:OPTION=VALUE for a run's NAME" in done.stderr.strip().splitlines()[-1]
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "eval").exists()


def test_score_checkpoints_scores_each_named_checkpoint(
    tiny_dataset: Path, tmp_path: Path, checkpoint: Path
) -> None:
    args = ["--data", str(tiny_dataset), "--episodes", "2", "--workers", "1"]
    done = _script("score_checkpoints.py", *args, f"a={checkpoint}", f"b={checkpoint}")
    assert done.returncode == 0, done.stderr
    rows = [json.loads(line) for line in done.stdout.splitlines()]
    assert [row["name"] for row in rows] == ["a", "b"]
    for row in rows:
        assert row["split"] == "val_seen" and 0.0 <= row["sr"] <= 1.0 and row["spl"] <= row["sr"]
    # The same checkpoint and seed score the same.
    assert {k: v for k, v in rows[0].items() if k not in ("name", "seconds")} == {
        k: v for k, v in rows[1].items() if k not in ("name", "seconds")
    }
    missing = _script("score_checkpoints.py", *args, f"c={tmp_path / 'none.safetensors'}")
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    assert len(missing.stderr.strip().splitlines()) == 1
