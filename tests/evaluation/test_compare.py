"""``signnav compare``: evaluation folders paired by episode, on the tiny dataset's oracle and random runs."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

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


def _copy(source: Path, to: Path, change=None, keep: int | None = None) -> Path:
    """A copy of an evaluation folder, its records passed through ``change(index, record)`` and cut to the
    first ``keep``."""
    shutil.copytree(source, to)
    records = read_records(to)[:keep]
    for i, record in enumerate(records):
        if change is not None:
            change(i, record)
    (to / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return to


def _fail_first(n: int):
    def change(i: int, record: dict) -> None:
        if i < n:
            record["success"] = False

    return change


@pytest.mark.filterwarnings("ignore:Precision loss:RuntimeWarning")  # scipy's, on differences all alike
def test_the_paired_figures_are_the_records_differences(runs: dict[str, Path]) -> None:
    result = compare_runs([runs["oracle"], runs["random"]])
    base = {r["episode_id"]: r for r in read_records(runs["oracle"])}
    other = {r["episode_id"]: r for r in read_records(runs["random"])}
    assert result["baseline"]["name"] == "oracle" and result["split"] == "val_seen"
    assert result["episodes"] == len(base) == len(other) and result["left_out"] == {"oracle": 0, "random": 0}
    (run,) = result["runs"]
    assert run["name"] == "random"
    ids = sorted(
        i for i in base if base[i]["nav_error_m"] is not None and other[i]["nav_error_m"] is not None
    )
    for field, column in (
        ("success", "sr"),
        ("ndtw", "ndtw"),
        ("spl", "spl"),
        ("nav_error_m", "nav_error_m"),
    ):
        x = np.array([float(base[i][field]) for i in ids])
        y = np.array([float(other[i][field]) for i in ids])
        assert result["baseline"]["means"][column] == pytest.approx(x.mean())
        assert run["means"][column] == pytest.approx(y.mean())
        assert run["diffs"][column]["diff"] == pytest.approx((y - x).mean())
        low, high = stats.ttest_rel(y, x).confidence_interval()  # the paired t interval, as scipy has it
        assert run["diffs"][column]["ci95"] == pytest.approx((high - low) / 2)
    lost = sum(base[i]["success"] and not other[i]["success"] for i in base)
    won = sum(other[i]["success"] and not base[i]["success"] for i in base)
    assert lost > 0  # the random agent fails where the oracle reaches the goal
    assert (run["mcnemar"]["baseline_only"], run["mcnemar"]["run_only"]) == (lost, won)
    assert run["mcnemar"]["z"] == pytest.approx((won - lost) / math.sqrt(won + lost))
    assert sum(s["episodes"] for s in run["by_scene"].values()) == len(base)
    assert run["by_scene"] and all(s["baseline_sr"] == 1.0 for s in run["by_scene"].values())


def test_a_run_against_a_copy_of_itself_differs_by_nothing(runs: dict[str, Path], tmp_path: Path) -> None:
    (run,) = compare_runs([runs["random"], _copy(runs["random"], tmp_path / "again")])["runs"]
    assert all(m["diff"] == 0.0 and m["ci95"] == 0.0 for m in run["diffs"].values())
    assert run["mcnemar"] == {"baseline_only": 0, "run_only": 0, "z": 0.0, "p": 1.0}


@pytest.mark.parametrize(("lost", "won", "p"), [(3, 0, 0.25), (1, 6, 0.125), (2, 8, 0.109375)])
def test_mcnemar_counts_only_the_episodes_one_agent_reached(
    runs: dict[str, Path], tmp_path: Path, lost: int, won: int, p: float
) -> None:
    # From the oracle's folder (every episode reached): `won` failures in the baseline's copy, then `lost`
    # others in the run's; the exact two-sided binomial p as tabled.
    n = len(read_records(runs["oracle"]))
    assert n >= lost + won
    base = _copy(runs["oracle"], tmp_path / "base", _fail_first(won))
    other = _copy(
        runs["oracle"], tmp_path / "other", lambda i, r: r.update(success=not won <= i < won + lost)
    )
    (run,) = compare_runs([base, other])["runs"]
    assert (run["mcnemar"]["baseline_only"], run["mcnemar"]["run_only"]) == (lost, won)
    assert run["mcnemar"]["z"] == pytest.approx((won - lost) / math.sqrt(won + lost))
    assert run["mcnemar"]["p"] == pytest.approx(p)
    assert run["diffs"]["sr"]["diff"] == pytest.approx((won - lost) / n)
    assert run["diffs"]["ndtw"]["diff"] == 0.0


def test_an_infinite_navigation_error_leaves_only_that_metric(runs: dict[str, Path], tmp_path: Path) -> None:
    lost = _copy(
        runs["random"], tmp_path / "lost", lambda i, r: r.update(nav_error_m=None) if i == 0 else None
    )
    result = compare_runs([runs["oracle"], lost])
    (run,) = result["runs"]
    assert run["diffs"]["nav_error_m"]["episodes"] < result["episodes"] == run["diffs"]["sr"]["episodes"]
    assert run["nav_error_infinite"] >= 1 and np.isfinite(run["diffs"]["nav_error_m"]["diff"])
    assert "Infinite navigation errors" in markdown(
        result
    ) and f"lost {run['nav_error_infinite']}" in markdown(result)


def test_episodes_not_every_folder_ran_are_left_out_and_said(runs: dict[str, Path], tmp_path: Path) -> None:
    part = _copy(runs["random"], tmp_path / "part", keep=len(read_records(runs["random"])) - 2)
    result = compare_runs([runs["oracle"], runs["random"], part])
    assert result["episodes"] == len(read_records(part))
    assert result["left_out"] == {"oracle": 2, "random": 2, "part": 0}
    assert "left out: oracle 2, random 2." in markdown(result)


def test_markdown_has_a_row_per_folder_and_the_numbers(runs: dict[str, Path], tmp_path: Path) -> None:
    other = _copy(runs["random"], tmp_path / "x" / "random")  # a second folder named `random`
    result = compare_runs([runs["oracle"], runs["random"], other])
    text = markdown(result)
    assert text.count("| oracle |") == 1  # the baseline's row; it is not tested against itself
    assert text.count(f"| {runs['random']} |") == 2 and text.count(f"| {other} |") == 2  # named by path
    sr = result["runs"][0]["diffs"]["sr"]
    assert f"({sr['diff']:+.3f} ± {sr['ci95']:.3f})" in text
    assert "McNemar z" in text and "exact p" in text


def test_cli_prints_markdown_or_json_and_writes_out(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    out = tmp_path / "cmp" / "table.md"
    assert main(["compare", str(runs["oracle"]), str(runs["random"]), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed == out.read_text() and "| random |" in printed
    assert main(["compare", str(runs["oracle"]), str(runs["random"]), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["name"] == "random"


def test_cli_refuses_what_cannot_be_paired_in_one_line(runs: dict[str, Path], tmp_path: Path, capsys) -> None:
    def longer(i: int, record: dict) -> None:  # episode 1's reference path a metre longer
        if i == 1:
            record["reference_length_m"] += 1.0

    moved = _copy(runs["random"], tmp_path / "moved", longer)
    empty = tmp_path / "empty"
    empty.mkdir()
    no_config = _copy(runs["random"], tmp_path / "no-config")
    (no_config / "config.json").unlink()
    no_split = _copy(runs["random"], tmp_path / "no-split")
    (no_split / "config.json").write_text("{}")
    apart = _copy(
        runs["random"], tmp_path / "apart", lambda i, r: r.update(episode_id=r["episode_id"] + 10**6)
    )
    cases = [
        ([runs["oracle"], runs["unseen"]], "not the same episodes"),
        ([runs["oracle"], moved], "is not oracle's episode"),
        ([runs["oracle"], empty], "no episodes.jsonl"),
        ([runs["oracle"], tmp_path / "absent"], "no such evaluation folder"),
        ([runs["oracle"], runs["oracle"] / "config.json"], "is not a folder"),
        ([runs["oracle"], no_config], "no config.json"),
        ([runs["oracle"], no_split], "names no split"),
        ([runs["oracle"], apart], "no episode that every folder ran"),
        ([runs["oracle"], runs["random"], runs["oracle"]], "given twice"),
        ([runs["oracle"]], "at least two"),
    ]
    for folders, message in cases:
        with pytest.raises(SignnavError, match=message):
            compare_runs(folders)
        if len(folders) > 1:
            assert main(["compare", *map(str, folders)]) == 2
            err = capsys.readouterr().err
            assert err.startswith("signnav: error:") and message in err and err.count("\n") == 1
    assert main(["compare", str(runs["oracle"]), str(runs["random"]), "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
