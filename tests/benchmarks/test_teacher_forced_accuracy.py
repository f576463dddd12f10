"""benchmarks/teacher_forced_accuracy.py on a tiny run's frame store: the shares it prints add up, and the
model's STOPs are counted from both sides."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")  # the learning stage's extra

from signnav.geometry import Action  # noqa: E402
from signnav.models import load_checkpoint, save_checkpoint  # noqa: E402
from signnav.training import train as training  # noqa: E402
from tests.training.test_train import _config  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "teacher_forced_accuracy.py"
ACTIONS = ("STOP", "FORWARD", "LEFT", "RIGHT")


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300)


def _right(row: dict, group: str) -> int:
    return round(row[group]["accuracy"] * row[group]["steps"])


@pytest.fixture(scope="module")
def run(tiny_dataset: Path, tmp_path_factory) -> Path:
    """A tiny teacher-forced run: its frame store holds the expert's episodes, tagged ``expert``."""
    out = tmp_path_factory.mktemp("tfa") / "run"
    training.train(_config(tiny_dataset, out, stage="teacher"))
    return out


def _always(run: Path, action: Action, out: Path) -> Path:
    """The run's model with its action head made to pick ``action`` at every step."""
    model, _ = load_checkpoint(run / "best.safetensors")
    last = model.head[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(-10.0)
        last.bias[int(action)] = 10.0
    return save_checkpoint(out, model)


def test_the_shares_add_up_and_the_models_stops_are_counted(run: Path) -> None:

    done = _run("--run", str(run), "--checkpoint", str(run / "best.safetensors"), "--episodes", "4")
    assert done.returncode == 0, done.stderr
    (row,) = [json.loads(line) for line in done.stdout.splitlines()]
    assert row["tag"] == "expert" and row["episodes"] == 4

    # Every scored step has one expert action, and is in view of a hint or not.
    steps = row["all"]["steps"]
    assert steps > 4 and sum(row[f"expert {a}"]["steps"] for a in ACTIONS) == steps
    assert row["hint in view"]["steps"] + row["no hint"]["steps"] == steps
    assert sum(_right(row, f"expert {a}") for a in ACTIONS) == _right(row, "all")
    # One STOP an episode for the expert; a step the model and the expert both call STOP is counted alike
    # from the expert's side and from the model's.
    assert row["expert STOP"]["steps"] == 4
    assert _right(row, "model STOP") == _right(row, "expert STOP")

    # A model that always stops stops at every step, and the expert agrees at the expert's stops only; one
    # that never stops has no such steps.
    stops = _run(
        "--run", str(run), "--checkpoint", str(_always(run, Action.STOP, run.parent / "stop.safetensors"))
    )
    (stopper,) = [json.loads(line) for line in stops.stdout.splitlines()]
    assert stopper["model STOP"]["steps"] == stopper["all"]["steps"]
    assert stopper["model STOP"]["accuracy"] == round(
        stopper["expert STOP"]["steps"] / stopper["all"]["steps"], 3
    )
    assert stopper["expert STOP"]["accuracy"] == 1.0
    walks = _run(
        "--run",
        str(run),
        "--checkpoint",
        str(_always(run, Action.MOVE_FORWARD, run.parent / "fwd.safetensors")),
    )
    (walker,) = [json.loads(line) for line in walks.stdout.splitlines()]
    assert walker["model STOP"]["steps"] == 0 and walker["expert FORWARD"]["accuracy"] == 1.0


def test_a_tag_the_store_lacks_is_one_line(run: Path) -> None:
    done = _run("--run", str(run), "--checkpoint", str(run / "best.safetensors"), "--tag", "dagger-9")
    assert done.returncode != 0
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("teacher_forced_accuracy: no episodes tagged 'dagger-9'") and "expert" in line
