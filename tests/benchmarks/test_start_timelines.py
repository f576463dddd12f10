"""benchmarks/start_timelines.py: who drove the START agent at each step, and the signals before failures."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")

from signnav.cli import main as signnav_main  # noqa: E402
from signnav.evaluation.runfolder import read_records  # noqa: E402
from signnav.geometry import Action  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "start_timelines.py"
WHO = {"model", "explore", "search", "circle", "lost", "hand_over"}


def _script():
    spec = importlib.util.spec_from_file_location("start_timelines", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300)


def _evaluate(data: Path, out: Path, *more: str) -> None:
    argv = ["eval", "--data", str(data), "--split", "val_seen", "--episodes", "3", "--workers", "1"]
    assert signnav_main([*argv, "--out", str(out), "--quiet", "--pictures", "0", *more]) == 0


def test_the_replay_gives_every_step_its_driver_and_the_folders_outcomes(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    from tests.agents.test_start import biased_checkpoint

    # A model that never stops: the rule agent explores, the model drives on, circles follow, and the
    # hand-over (here at step 40) gives the rest to the rule agent.
    path = biased_checkpoint(tmp_path / "forward.safetensors", (0.0, 50.0, 20.0, 10.0))
    options = ["--agent-set", "hand_over=40", "--agent-set", "look_again=10"]
    _evaluate(tiny_dataset, tmp_path / "start", "--agent", "start", "--checkpoint", str(path), *options)
    _evaluate(tiny_dataset, tmp_path / "rule", "--agent", "rule")
    out_file = tmp_path / "timelines.jsonl"
    done = _run(
        "--eval",
        str(tmp_path / "start"),
        "--rule",
        str(tmp_path / "rule"),
        "--workers",
        "1",
        "--out",
        str(out_file),
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["episodes"] == 3 and out["replayed_as_recorded"] == 3
    assert out["replayed_sr"] == out["folder_sr"] and out["signals_before_step"] == 40
    records = {r["episode_id"]: r for r in read_records(tmp_path / "start")}
    timelines = [json.loads(line) for line in out_file.read_text().splitlines()]
    assert sorted(t["episode_id"] for t in timelines) == sorted(records)
    for timeline in timelines:
        steps = timeline["steps"]
        record = records[timeline["episode_id"]]
        assert len(steps) == record["steps"] and timeline["success"] == record["success"]
        assert {s["who"] for s in steps} <= WHO
        assert [s["who"] == "hand_over" for s in steps] == [i >= 40 for i in range(len(steps))]
        assert all((s["p"] is not None) == (s["who"] == "model") for s in steps)
        # With a sign in view the model drives (until the hand-over); a circle's steps are turns left.
        assert all(s["who"] in ("model", "hand_over") for s in steps if s["hint"])
        assert all(s["action"] == int(Action.TURN_LEFT) for s in steps if s["who"] == "circle")
        assert steps[-1]["d"] == pytest.approx(record["nav_error_m"], abs=0.01)
    assert sum(out["steps_by_who"].values()) == sum(r["steps"] for r in records.values())
    assert {"model", "circle", "hand_over"} <= set(out["steps_by_who"])  # the model drove, circled, gave up
    for signal in out["signals"].values():
        assert signal["fired"] == signal["then_success"] + signal["then_failure"]
        assert signal["failure_rule_reached"] <= signal["then_failure"]


def test_signals_fire_at_the_first_step_they_hold() -> None:
    script = _script()

    def step(who: str, p: float | None = None) -> dict:
        return {"who": who, "hint": False, "p": p, "action": 1, "d": 5.0}

    steps = [step("explore")] * 3 + [step("model", 0.9)] * 5 + [step("circle")] * 4 + [step("lost")] * 2
    steps += [step("model", 0.2)] * 20 + [step("circle")] * 2 + [step("model", 0.9)] * 3
    fired = script.first_signals(steps, limit=len(steps))
    assert fired["lost"] == 12
    assert fired["second_circle"] == 34
    # Twenty of the model's steps are first at step 28: 5 of 0.9 and 15 of 0.2, a mean of 0.375.
    assert fired["unsure<0.5"] == 28 and fired["unsure<0.45"] == 28
    assert script.first_signals(steps, limit=12)["lost"] is None  # not before the limit
    rows = [
        {"episode_id": 1, "success": False, "steps": steps},
        {"episode_id": 2, "success": True, "steps": steps},
        {"episode_id": 3, "success": True, "steps": [step("model", 0.9)] * 30},
    ]
    out = script.summarise(rows, limit=len(steps), rule={1: True, 2: False, 3: True})
    assert out["signals"]["lost"] == {
        "fired": 2,
        "then_success": 1,
        "then_failure": 1,
        "failure_rule_reached": 1,
    }
    assert out["signals"]["unsure<0.45"]["fired"] == 2
    assert out["steps_by_who"]["model"] == 2 * 28 + 30


def test_a_folder_that_is_not_of_start_is_one_line(tiny_dataset: Path, tmp_path: Path) -> None:
    _evaluate(tiny_dataset, tmp_path / "rule", "--agent", "rule")
    done = _run("--eval", str(tmp_path / "rule"))
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "not a START" in done.stderr
