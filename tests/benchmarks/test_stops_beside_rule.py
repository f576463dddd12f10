"""benchmarks/stops_beside_rule.py on the tiny dataset: the model's STOPs beside the rule agent's goal."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")

from signnav.cli import main as signnav_main  # noqa: E402
from signnav.evaluation.runfolder import read_records  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "stops_beside_rule.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300)


def _stopping_checkpoint(folder: Path) -> Path:
    """A tiny checkpoint whose model says STOP at its first step."""
    from tests.agents.test_start import biased_checkpoint

    return biased_checkpoint(folder / "stop.safetensors", (50.0, 0.0, 0.0, 0.0))


def _evaluate(data: Path, out: Path, *more: str) -> None:
    argv = ["eval", "--data", str(data), "--split", "val_seen", "--episodes", "4", "--workers", "1"]
    assert signnav_main([*argv, "--out", str(out), "--quiet", "--pictures", "0", *more]) == 0


def test_it_replays_the_folder_and_counts_the_models_stops(tiny_dataset: Path, tmp_path: Path) -> None:
    path = _stopping_checkpoint(tmp_path)
    _evaluate(tiny_dataset, tmp_path / "start", "--agent", "start", "--checkpoint", str(path))
    done = _run("--eval", str(tmp_path / "start"))
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    records = read_records(tmp_path / "start")
    assert out["episodes"] == 4 and out["replayed_as_recorded"] == 4
    assert out["replayed_sr"] == out["folder_sr"]
    # The rule agent explores until a hint is in view; then the model has the robot and stops at once.
    model_stops = sum(r["end"] == "stop" and r["steps"] <= 300 for r in records)
    assert model_stops > 0 and out["model_stops"] == model_stops
    assert sum(sum(cells.values()) for cells in out["stops"].values()) == model_stops
    assert sum(out["stops"]["success"].values()) == sum(r["success"] and r["steps"] <= 300 for r in records)
    for check in out["checks"].values():  # a check at a larger R overrules no more
        assert check["right_overruled"] + check["wrong_overruled"] <= model_stops
    counts = [sum(c.values()) for c in out["checks"].values()]
    assert counts == sorted(counts, reverse=True)


def test_a_folder_without_a_rule_agent_or_not_of_start_is_one_line(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    _evaluate(tiny_dataset, tmp_path / "rule", "--agent", "rule")
    done = _run("--eval", str(tmp_path / "rule"))
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "not a START" in done.stderr
    path = _stopping_checkpoint(tmp_path)
    bare = ["--agent-set", "explore=false", "--agent-set", "look_again=null", "--agent-set", "hand_over=null"]
    _evaluate(tiny_dataset, tmp_path / "bare", "--agent", "start", "--checkpoint", str(path), *bare)
    done = _run("--eval", str(tmp_path / "bare"))
    assert done.returncode == 2 and "runs no rule agent beside its model" in done.stderr


def test_the_table_sorts_the_models_stops_and_counts_what_each_check_would_overrule() -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("stops_beside_rule", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)

    def row(success: bool, rule_m: float | None, mount: str = "wall") -> dict:
        stop = {"rule_m": rule_m, "mount": mount if rule_m is not None else "none", "true_m": 0.3}
        return {"episode_id": 0, "success": success, "stop": stop}

    rows = [row(True, 0.2), row(True, 0.7), row(True, 2.5), row(True, None), row(False, 1.3, "hanging")]
    rows.append({"episode_id": 9, "success": False, "stop": None})  # no STOP of the model's: not counted
    out = script.summarise(rows)
    assert out["model_stops"] == 5
    assert out["stops"]["success"] == {"none none": 1, "wall 0-0.6": 1, "wall 0.6-1": 1, "wall 2+": 1}
    assert out["stops"]["failure"] == {"hanging 1-1.5": 1}
    assert out["checks"]["0.6"] == {"right_overruled": 2, "wrong_overruled": 1}
    assert out["checks"]["1.2"] == {"right_overruled": 1, "wrong_overruled": 1}
    assert out["checks"]["1.5"] == {"right_overruled": 1, "wrong_overruled": 0}


def test_a_folder_config_that_is_not_an_evaluations_is_refused(tmp_path: Path) -> None:
    from signnav.errors import SignnavError
    from signnav.evaluation.runfolder import read_config

    with pytest.raises(SignnavError, match="no readable config.json"):
        read_config(tmp_path)
    (tmp_path / "config.json").write_text("{")
    with pytest.raises(SignnavError, match="no readable config.json"):
        read_config(tmp_path)
    (tmp_path / "config.json").write_text('{"agent": "rule"}')
    with pytest.raises(SignnavError, match="is not a signnav eval config"):
        read_config(tmp_path)
