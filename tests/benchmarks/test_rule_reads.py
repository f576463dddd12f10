"""benchmarks/rule_reads.py on the tiny dataset: the rule agent's reads scored against the truth, its
episodes as `signnav eval` runs them, and the mistakes it refuses."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from signnav.cli import main as signnav_main

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "rule_reads.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300)


def test_rule_reads_scores_the_reads_and_runs_the_episodes_as_eval_does(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    args = ["--data", str(tiny_dataset), "--split", "val_seen", "--episodes", "6"]
    done = _run(*args)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["setup"]["episodes"] == 6 and out["setup"]["true_reads"] is False
    bins = out["by_score"]
    assert sum(b["reads"] for b in bins) == out["frames_with_a_hint"] > 0
    assert out["trusted_reads"] == sum(b["reads"] for b in bins if float(b["score"].split("-")[0]) >= 0.5)
    assert 0.9 <= out["trusted_right"] <= 1.0  # the tiny scenes' signs are read right nearly always
    for b in bins:
        assert b["right"] is None or 0.0 <= b["right"] <= 1.0

    # The same six episodes through signnav eval: the same successes.
    assert (
        signnav_main(
            ["eval", "--agent", "rule", *args, "--out", str(tmp_path / "eval"), "--workers", "1", "--quiet"]
        )
        == 0
    )
    records = [json.loads(line) for line in (tmp_path / "eval" / "episodes.jsonl").read_text().splitlines()]
    assert out["episodes"]["all"]["sr"] == round(sum(r["success"] for r in records) / len(records), 4)
    assert out["episodes"]["all"]["at_step_limit"] == sum(r["end"] != "stop" for r in records)
    mean_ndtw = sum(r["ndtw"] for r in records) / len(records)
    assert out["episodes"]["all"]["ndtw"] == pytest.approx(mean_ndtw, abs=2e-4)

    again = _run(*args, "--workers", "2")  # the same figures from two workers
    assert again.returncode == 0, again.stderr
    assert again.stdout == done.stdout


def test_a_sharper_sensor_shows_more_hints(tiny_dataset: Path) -> None:
    args = ["--data", str(tiny_dataset), "--split", "val_seen", "--episodes", "4"]
    plain = _run(*args)
    sharp = _run(*args, "--sensor", "min_sensor_pixels=10")
    assert plain.returncode == 0 and sharp.returncode == 0, plain.stderr + sharp.stderr
    out = json.loads(sharp.stdout)
    assert out["setup"]["sensor"] == {"min_sensor_pixels": 10}
    assert out["frames_with_a_hint"] > json.loads(plain.stdout)["frames_with_a_hint"]  # smaller glyphs read


def test_true_reads_stand_in_for_the_agents_reader(tiny_dataset: Path) -> None:
    # The agent trusts only a read scored 1.0: its own reader seldom is that sure, the truth always is.
    args = ["--data", str(tiny_dataset), "--split", "val_seen", "--episodes", "6", "--agent-set"]
    own = _run(*args, "min_read_score=1.0")
    true = _run(*args, "min_read_score=1.0", "--true-reads")
    assert own.returncode == 0 and true.returncode == 0, own.stderr + true.stderr
    own_out, true_out = json.loads(own.stdout), json.loads(true.stdout)
    assert true_out["setup"]["true_reads"] is True
    assert true_out["episodes"]["all"]["sr"] > own_out["episodes"]["all"]["sr"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--sensor", "min_sensor_pixels"], "--sensor takes FIELD=VALUE"),
        (["--sensor", "no_such_knob=1"], "no_such_knob: not a HintConfig field"),
        (["--sensor", "min_sensor_pixels=-5"], "min_sensor_pixels"),
        (["--agent-set", "stop_radius=true"], "stop_radius must be a number"),
        (["--kind", "castle"], "no 'castle' episodes"),
        (["--episodes", "0"], "must be >= 1"),
        (["--seed", "-1"], "seed must be an integer"),
        (["--every", "2"], "--every goes with --kind"),
        (["--kind", "airport", "--episodes", "3"], "not both"),
        (["--sensor", "hfov_deg=60"], "not a HintConfig field"),
    ],
)
def test_rule_reads_names_a_mistake_in_one_line(tiny_dataset: Path, extra: list[str], message: str) -> None:
    done = _run("--data", str(tiny_dataset), "--split", "val_seen", *extra)
    assert done.returncode != 0
    assert message in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and done.stdout == ""


def test_rule_reads_refuses_a_folder_that_is_not_a_dataset(tmp_path: Path) -> None:
    done = _run("--data", str(tmp_path), "--split", "val_seen")
    assert done.returncode != 0 and "Traceback" not in done.stderr and done.stdout == ""
    assert done.stderr.startswith("rule_reads: ") and len(done.stderr.strip().splitlines()) == 1
