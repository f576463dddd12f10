"""``signnav compare``: evaluation folders paired by episode, on the tiny dataset's oracle and random runs."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from signnav.cli import main
from signnav.errors import SignnavError
from signnav.evaluation import EvalConfig, evaluate
from signnav.evaluation.compare import compare_runs, markdown
from signnav.evaluation.runfolder import read_records


@pytest.fixture(scope="module")
def runs(tiny_dataset: Path, tmp_path_factory) -> dict[str, Path]:
    """The oracle and the random agent (cut at 60 steps) on the tiny dataset's val_seen, and the oracle on
    val_unseen."""
    root = tmp_path_factory.mktemp("compare")
    out = {}
    for name, agent, split in (
        ("oracle", "oracle", "val_seen"),
        ("random", "random", "val_seen"),
        ("unseen", "oracle", "val_unseen"),
    ):
        out[name] = root / name
        evaluate(
            EvalConfig(
                agent=agent,
                data=str(tiny_dataset),
                split=split,
                out=str(out[name]),
                progress=False,
                pictures=0,
                max_steps=60 if agent == "random" else None,
            )
        )
    return out


def _rewrite(folder: Path, change) -> None:
    """Rewrite ``folder``'s episode records through ``change(index, record)``."""
    records = read_records(folder)
    for i, record in enumerate(records):
        change(i, record)
    (folder / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))


def test_the_paired_figures_are_the_records_differences(runs: dict[str, Path]) -> None:
    result = compare_runs([runs["oracle"], runs["random"]])
    base = {r["episode_id"]: r for r in read_records(runs["oracle"])}
    other = {r["episode_id"]: r for r in read_records(runs["random"])}
    assert result["baseline"] == "oracle" and result["split"] == "val_seen"
    (run,) = result["runs"]
    assert run["name"] == "random" and run["episodes"] == len(base) == len(other)
    ids = sorted(base)
    fields = (("success", "sr"), ("ndtw", "ndtw"), ("spl", "spl"), ("nav_error_m", "nav_error_m"))
    for field, column in fields:
        x = np.array([float(base[i][field]) for i in ids])
        y = np.array([float(other[i][field]) for i in ids])
        m = run["metrics"][column]
        assert m["baseline"] == pytest.approx(x.mean()) and m["run"] == pytest.approx(y.mean())
        assert m["diff"] == pytest.approx((y - x).mean())
        assert m["ci95"] >= 0.0
    lost = sum(base[i]["success"] and not other[i]["success"] for i in ids)
    won = sum(other[i]["success"] and not base[i]["success"] for i in ids)
    assert lost > 0  # the random agent fails where the oracle reaches the goal
    assert (run["mcnemar"]["baseline_only"], run["mcnemar"]["run_only"]) == (lost, won)
    assert run["mcnemar"]["z"] == pytest.approx((won - lost) / math.sqrt(won + lost))
    assert sum(s["episodes"] for s in run["by_scene"].values()) == len(ids)
    assert run["by_scene"] and all(s["baseline_sr"] == 1.0 for s in run["by_scene"].values())


def test_a_run_against_itself_differs_by_nothing(runs: dict[str, Path]) -> None:
    (run,) = compare_runs([runs["random"], runs["random"]])["runs"]
    assert all(m["diff"] == 0.0 and m["ci95"] == 0.0 for m in run["metrics"].values())
    assert run["mcnemar"] == {"baseline_only": 0, "run_only": 0, "z": 0.0, "p": 1.0}


def test_mcnemar_counts_only_the_episodes_one_agent_reached(runs: dict[str, Path], tmp_path: Path) -> None:
    worse = tmp_path / "worse"
    shutil.copytree(runs["oracle"], worse)
    _rewrite(worse, lambda i, r: r.update(success=False) if i < 3 else None)  # three fewer successes
    (run,) = compare_runs([runs["oracle"], worse])["runs"]
    n = run["episodes"]
    assert run["mcnemar"]["baseline_only"] == 3 and run["mcnemar"]["run_only"] == 0
    assert run["mcnemar"]["z"] == pytest.approx(-math.sqrt(3))
    assert run["mcnemar"]["p"] == pytest.approx(2 * 0.5**3)  # exact two-sided binomial test
    assert run["metrics"]["sr"]["diff"] == pytest.approx(-3 / n)
    assert run["metrics"]["ndtw"]["diff"] == 0.0


def test_an_infinite_navigation_error_leaves_only_that_metric(runs: dict[str, Path], tmp_path: Path) -> None:
    lost = tmp_path / "lost"
    shutil.copytree(runs["random"], lost)
    _rewrite(lost, lambda i, r: r.update(nav_error_m=None) if i == 0 else None)  # recorded so when infinite
    (run,) = compare_runs([runs["oracle"], lost])["runs"]
    assert run["metrics"]["nav_error_m"]["episodes"] == run["episodes"] - 1
    assert run["metrics"]["sr"]["episodes"] == run["episodes"]
    assert np.isfinite(run["metrics"]["nav_error_m"]["diff"])


def test_episodes_only_one_run_has_are_left_out_and_said(runs: dict[str, Path], tmp_path: Path) -> None:
    part = tmp_path / "part"
    shutil.copytree(runs["random"], part)
    records = read_records(part)
    (part / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records[:-2]))
    (run,) = compare_runs([runs["oracle"], part])["runs"]
    assert run["episodes"] == len(records) - 2
    assert (run["only_baseline"], run["only_run"]) == (2, 0)
    assert "2 episodes only in `oracle`" in markdown(compare_runs([runs["oracle"], part]))


def test_markdown_names_every_run_and_the_test(runs: dict[str, Path]) -> None:
    text = markdown(compare_runs([runs["oracle"], runs["random"], runs["random"]]))
    assert "| oracle |" not in text.split("McNemar")[1]  # the baseline is not tested against itself
    assert text.count(str(runs["random"])) == 4  # two runs of one name are named by their paths
    assert "McNemar z" in text and "95 %" in text


def test_cli_prints_markdown_or_json_and_writes_out(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    out = tmp_path / "cmp" / "table.md"
    assert main(["compare", str(runs["oracle"]), str(runs["random"]), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed == out.read_text() and "| random |" in printed
    assert main(["compare", str(runs["oracle"]), str(runs["random"]), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["name"] == "random"


def test_cli_refuses_what_cannot_be_paired_in_one_line(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    moved = tmp_path / "moved"
    shutil.copytree(runs["random"], moved)

    def longer(i: int, record: dict) -> None:  # episode 1's reference path a metre longer
        if i == 1:
            record["reference_length_m"] += 1.0

    _rewrite(moved, longer)
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        ([runs["oracle"], runs["unseen"]], "not the same episodes"),
        ([runs["oracle"], moved], "is not oracle's episode"),
        ([runs["oracle"], empty], "no episodes.jsonl"),
        ([runs["oracle"], tmp_path / "absent"], "no such evaluation folder"),
    ]
    for folders, message in cases:
        with pytest.raises(SignnavError, match=message):
            compare_runs(folders)
        assert main(["compare", *map(str, folders)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("signnav: error:") and message in err and err.count("\n") == 1
    with pytest.raises(SignnavError, match="at least two"):
        compare_runs([runs["oracle"]])
