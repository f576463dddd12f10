"""``signnav eval`` end to end on the tiny dataset: the files it writes, resuming, workers, long-horizon
bins."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from signnav.cli import main
from signnav.env.data import Dataset
from signnav.episodes.format import Episode, episodes_path, read_episodes
from signnav.errors import SignnavError
from signnav.evaluation import EvalConfig, evaluate
from signnav.evaluation.records import summarize
from signnav.evaluation.report import report_markdown
from signnav.evaluation.runfolder import read_records


def _options(data: Path, out: Path, **kw) -> EvalConfig:
    base = dict(agent="oracle", data=str(data), split="val_seen", out=str(out), progress=False, pictures=2)
    base.update(kw)
    return EvalConfig(**base)


def _lines(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


def test_oracle_run_writes_summary_episodes_report_and_pictures(tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "oracle"
    summary = evaluate(_options(tiny_dataset, out))
    episodes = read_episodes(episodes_path(tiny_dataset, "val_seen"))
    for key in (
        "sr",
        "ndtw",
        "sdtw",
        "spl",
        "path_length_m",
        "nav_error_m",
        "oracle_sr",
        "episodes",
        "steps",
        "seconds",
    ):
        assert key in summary
    assert summary["episodes"] == len(episodes)
    assert summary["sr"] == 1.0 and summary["oracle_sr"] == 1.0
    assert summary["ndtw"] > 0.9 and summary["sdtw"] == summary["ndtw"]
    assert summary["nav_error_m"] < 0.5
    assert json.loads((out / "summary.json").read_text())["sr"] == 1.0
    lines = _lines(out)
    assert [r["episode_id"] for r in lines] == [e.episode_id for e in episodes]
    first = lines[0]
    assert first["end"] == "stop" and first["success"] is True
    path = np.asarray(first["path"])
    start = np.asarray(episodes[0].start_position[:2])
    assert path.shape[1] == 2 and np.allclose(path[0], start, atol=1e-3)
    assert np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) > 0)  # turns add no points
    assert summary["steps"] == sum(r["steps"] for r in lines)
    report = (out / "report.md").read_text()
    assert "| SR |" in report and "1.000" in report
    assert len(list((out / "pictures").glob("*.png"))) == 2
    # The tiny preset's two seen buildings are of two kinds: the summary and the report split by kind.
    kinds = Dataset(tiny_dataset).scene_kinds()
    run_kinds = sorted({kinds[e.scene_id] for e in episodes})
    assert len(run_kinds) == 2 and sorted(summary["by_kind"]) == run_kinds
    assert sum(k["episodes"] for k in summary["by_kind"].values()) == len(episodes)
    assert "## By kind of building" in report and f"| {run_kinds[0]} |" in report


def test_random_agent_draws_the_experts_action_frequencies_reproducibly(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    from signnav.agents.random import RANDOM_ACTION_PROBS

    summary = evaluate(_options(tiny_dataset, tmp_path / "random", agent="random", max_steps=60, pictures=0))
    again = evaluate(_options(tiny_dataset, tmp_path / "again", agent="random", max_steps=60, pictures=0))
    other = evaluate(
        _options(tiny_dataset, tmp_path / "other", agent="random", max_steps=60, pictures=0, seed=1)
    )
    strip = lambda rows: [{k: v for k, v in r.items() if k != "seconds"} for r in rows]  # noqa: E731
    assert strip(_lines(tmp_path / "random")) == strip(_lines(tmp_path / "again"))
    assert strip(_lines(tmp_path / "random")) != strip(_lines(tmp_path / "other"))
    records = _lines(tmp_path / "random")
    # Every episode ends by STOP (drawn 1.5 % of the time) or at its 60-step limit, never beyond it.
    assert all(r["steps"] <= 60 and r["max_steps"] == 60 for r in records)
    assert all((r["end"] == "max_steps") == (r["steps"] == 60) for r in records)
    stopped = sum(r["end"] == "stop" for r in records)
    steps = sum(r["steps"] for r in records)
    assert stopped == len(records) - summary["ended_by_max_steps"]
    # STOPs per step near the drawn frequency (binomial: within 4 sigma).
    p = RANDOM_ACTION_PROBS[0]
    assert abs(stopped - p * steps) <= 4 * (p * (1 - p) * steps) ** 0.5 + 1
    assert summary["sr"] < 1.0 and summary["sr"] == again["sr"] and other["episodes"] == summary["episodes"]


def test_the_runner_reports_dtw_at_both_thresholds_and_per_episode_limits(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    from signnav import metrics
    from signnav.sim.simulator import SimConfig, episode_step_limit

    out = tmp_path / "rule"
    summary = evaluate(_options(tiny_dataset, out, agent="rule", episodes=4, pictures=0))
    assert summary["dtw_thresholds_m"] == {"ndtw": 1.0, "ndtw_3m": 3.0}
    episodes = {e.episode_id: e for e in read_episodes(episodes_path(tiny_dataset, "val_seen"))}
    for record in _lines(out):
        episode = episodes[record["episode_id"]]
        path, reference = np.asarray(record["path"]), episode.reference_path[:, :2]
        assert record["ndtw"] == pytest.approx(
            metrics.ndtw(path, reference, 1.0), abs=1e-3
        )  # path kept to 1 mm
        assert record["ndtw_3m"] == pytest.approx(metrics.ndtw(path, reference, 3.0), abs=1e-3)
        assert record["ndtw_3m"] >= record["ndtw"]
        assert record["max_steps"] == episode_step_limit(episode, SimConfig())
    report = (out / "report.md").read_text()
    assert "NDTW 3m" in report and "d_th = 1 m" in report


def test_resume_runs_only_what_is_missing_and_keeps_a_torn_line_out(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    out = tmp_path / "resume"
    evaluate(_options(tiny_dataset, out, episodes=3))
    before = _lines(out)
    assert len(before) == 3
    with open(out / "episodes.jsonl", "a") as f:
        f.write('{"episode_id": 7, "trunc')  # an interrupted write
    torn = (out / "episodes.jsonl").read_bytes()
    assert read_records(out) == before  # the reader for scripts passes over the torn line ...
    assert (out / "episodes.jsonl").read_bytes() == torn  # ... and leaves the file as it was
    redone = dict(before[0], steps=before[0]["steps"] + 1)  # an episode recorded again: the last one counts
    (tmp_path / "again").mkdir()
    (tmp_path / "again" / "episodes.jsonl").write_text(
        "".join(json.dumps(r) + "\n" for r in [*before, redone])
    )
    assert read_records(tmp_path / "again") == [redone, *before[1:]]
    with pytest.raises(SignnavError, match="no episodes.jsonl here"):
        read_records(tmp_path)
    summary = evaluate(_options(tiny_dataset, out, episodes=6))
    after = _lines(out)
    episodes = read_episodes(episodes_path(tiny_dataset, "val_seen"))
    ids = [episodes[(i * len(episodes)) // 6].episode_id for i in range(6)]  # spread over the split
    assert [r["episode_id"] for r in after] == ids
    by_id = {r["episode_id"]: r for r in after}
    assert all(by_id[r["episode_id"]] == r for r in before)  # the finished ones are kept as they were
    assert summary["episodes"] == 6


def test_the_machines_that_ran_are_recorded_once_each_and_a_read_back_run_adds_none(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    from signnav.machine import INSTRUCTION_SETS, describe

    out = tmp_path / "machines"
    here = describe()
    assert here["cpus"] >= 1 and set(here["instruction_sets"]) <= set(INSTRUCTION_SETS)
    assert evaluate(_options(tiny_dataset, out, episodes=2))["machines"] == [here]
    assert "Ran on: " in (out / "report.md").read_text()
    # The same run read back (nothing left to run) and resumed on this machine: still one machine.
    assert evaluate(_options(tiny_dataset, out, episodes=2))["machines"] == [here]
    assert evaluate(_options(tiny_dataset, out, episodes=4))["machines"] == [here]  # 2 of 4: nested
    # Episodes run on another machine are said to be: the run lists both, in order.
    other = dict(here, cpu="another CPU", instruction_sets=["avx2"])
    run = json.loads((out / "run.json").read_text())
    (out / "run.json").write_text(json.dumps(dict(run, machines=[other])))
    assert evaluate(_options(tiny_dataset, out, episodes=4))["machines"] == [other]  # nothing ran here
    summary = evaluate(_options(tiny_dataset, out, episodes=8))
    recorded = json.loads((out / "run.json").read_text())["machines"]
    assert summary["machines"] == recorded == [other, here]
    report = (out / "report.md").read_text()
    assert "Ran on: another CPU " in report and " (avx2), " in report
    # A folder from before machines were named: its earlier episodes' machine is said to be unknown.
    (out / "run.json").write_text(json.dumps({k: v for k, v in run.items() if k != "machines"}))
    summary = evaluate(_options(tiny_dataset, out))  # all of them
    assert summary["machines"] == [{"cpu": "not recorded"}, here]
    assert "Ran on: a machine not recorded; then " in (out / "report.md").read_text()


def test_a_folder_of_another_evaluation_is_refused(tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "other"
    evaluate(_options(tiny_dataset, out, episodes=2))
    with pytest.raises(SignnavError, match="another evaluation"):
        evaluate(_options(tiny_dataset, out, episodes=2, agent="random"))
    evaluate(_options(tiny_dataset, out, episodes=2, agent="random", overwrite=True))


def test_results_do_not_depend_on_the_worker_count(tiny_dataset: Path, tmp_path: Path) -> None:
    one = evaluate(
        _options(tiny_dataset, tmp_path / "one", agent="random", episodes=6, max_steps=40, pictures=0)
    )
    two = evaluate(
        _options(
            tiny_dataset, tmp_path / "two", agent="random", episodes=6, max_steps=40, pictures=0, workers=2
        )
    )
    strip = lambda rows: [{k: v for k, v in r.items() if k != "seconds"} for r in rows]  # noqa: E731
    assert strip(_lines(tmp_path / "one")) == strip(_lines(tmp_path / "two"))
    for key in ("sr", "ndtw", "spl", "steps"):
        assert one[key] == two[key]


def test_distance_bins_give_the_table_ii_layout() -> None:
    records = [
        {
            "success": s,
            "ndtw": 0.5,
            "sdtw": 0.5 * s,
            "spl": 0.4 * s,
            "path_length_m": 40.0,
            "nav_error_m": 1.0,
            "oracle_success": True,
            "trajectory_error_m": e,
            "reference_length_m": b,
            "steps": 10,
            "end": "stop",
            "distance_bin": b,
            "scene_id": scene,
        }
        for s, e, b, scene in [(True, 0.2, 40.0, "a"), (False, 0.4, 40.0, "b"), (True, 0.3, 120.0, "b")]
    ]
    summary = summarize(records)
    assert summary["by_scene"]["a"]["sr"] == 1.0 and summary["by_scene"]["b"]["sr"] == 0.5
    assert summary["by_distance"]["40.0"]["sr"] == 0.5
    assert summary["by_distance"]["40.0"]["trajectory_error_m"] == pytest.approx(0.3)
    assert summary["by_distance"]["120.0"]["episodes"] == 1
    summary.update(agent="x", split="val_seen", data="d", seconds=1.0, episodes_per_minute=1.0)
    # as read back from summary.json, whose keys are sorted as text: the table still goes by length
    summary["by_distance"] = dict(sorted(summary["by_distance"].items()))
    report = report_markdown(summary)
    assert "| | 40.0 m | 120.0 m |" in report and "| SR | 0.500 | 1.000 |" in report


def test_cli_eval_errors_are_one_line(tiny_dataset: Path, tmp_path: Path, capsys) -> None:
    code = main(
        [
            "eval",
            "--agent",
            "nobody",
            "--data",
            str(tiny_dataset),
            "--split",
            "val_seen",
            "--out",
            str(tmp_path / "x"),
        ]
    )
    assert code == 2
    assert "unknown agent 'nobody'" in capsys.readouterr().err
    code = main(
        [
            "eval",
            "--agent",
            "oracle",
            "--data",
            str(tiny_dataset),
            "--split",
            "nope",
            "--out",
            str(tmp_path / "y"),
        ]
    )
    assert code == 2
    assert "unknown split" in capsys.readouterr().err


def test_episode_info_survives_the_file(tmp_path: Path, tiny_dataset: Path) -> None:
    episode = read_episodes(episodes_path(tiny_dataset, "val_seen"))[0]
    tagged = Episode.from_dict({**episode.to_dict(), "info": {"distance_bin": 40.0}})
    assert tagged.info["distance_bin"] == 40.0


def test_a_local_ray_cluster_gives_the_same_results(tiny_dataset: Path, tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="Ray is optional: pip install 'signnav[ray]'")
    local = evaluate(_options(tiny_dataset, tmp_path / "local", episodes=4, pictures=0))
    ray_run = evaluate(
        _options(tiny_dataset, tmp_path / "ray", episodes=4, pictures=0, ray="local", workers=2)
    )
    strip = lambda rows: [{k: v for k, v in r.items() if k != "seconds"} for r in rows]  # noqa: E731
    assert strip(_lines(tmp_path / "local")) == strip(_lines(tmp_path / "ray"))
    assert ray_run["workers"] == "ray:local" and ray_run["sr"] == local["sr"]


def test_cli_eval_refuses_an_unknown_noise_profile_in_one_line(
    tiny_dataset: Path, tmp_path: Path, capsys
) -> None:
    argv = ["eval", "--agent", "oracle", "--data", str(tiny_dataset), "--split", "val_seen"]
    code = main([*argv, "--out", str(tmp_path / "x"), "--noise", "bogus"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "unknown noise profile 'bogus'; profiles are clean, realistic, harsh" in err
    code = main([*argv, "--out", str(tmp_path / "y"), "--crop-from", "camera"])
    assert code == 2 and "crop_from must be one of sensor, observation" in capsys.readouterr().err


def test_the_noise_profile_is_recorded_keyed_and_seeded(tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "realistic"
    summary = evaluate(_options(tiny_dataset, out, episodes=3, noise="realistic", pictures=0))
    assert summary["noise"] == "realistic" and summary["crop_from"] == "sensor" and summary["arrival_hint"]
    assert json.loads((out / "summary.json").read_text())["noise"] == "realistic"
    assert "Noise profile: `realistic`" in (out / "report.md").read_text()
    again = evaluate(_options(tiny_dataset, tmp_path / "again", episodes=3, noise="realistic", pictures=0))
    assert [r["path"] for r in _lines(out)] == [r["path"] for r in _lines(tmp_path / "again")]
    clean = evaluate(_options(tiny_dataset, tmp_path / "clean", episodes=3, pictures=0))
    assert clean["noise"] == "clean" and again["sr"] == summary["sr"]
    assert [r["path"] for r in _lines(out)] != [r["path"] for r in _lines(tmp_path / "clean")]
    with pytest.raises(SignnavError, match="another evaluation"):  # the profile is part of the run's key
        evaluate(_options(tiny_dataset, out, episodes=3, pictures=0))


def test_report_says_per_scene_how_episodes_ended() -> None:
    def record(scene: str, success: bool, end: str) -> dict:
        return {
            "success": success,
            "ndtw": 0.5,
            "sdtw": 0.5 * success,
            "spl": 0.4 * success,
            "path_length_m": 10.0,
            "nav_error_m": 0.5 if success else 6.0,
            "oracle_success": success,
            "trajectory_error_m": 1.0,
            "reference_length_m": 9.0,
            "steps": 40 if end == "stop" else 500,
            "end": end,
            "scene_id": scene,
        }

    records = [
        record("airport-01", True, "stop"),
        record("airport-01", False, "stop"),
        record("airport-01", False, "max_steps"),
        record("hospital-00", True, "stop"),
    ]
    summary = summarize(records)
    assert summary["ended_by_wrong_stop"] == 1 and summary["ended_by_max_steps"] == 1
    assert summary["by_scene"]["airport-01"]["ended_by_wrong_stop"] == 1
    assert "by_kind" not in summary  # no kinds given
    summary.update(agent="x", split="val_seen", data="d", seconds=1.0, episodes_per_minute=1.0)
    report = report_markdown(summary)
    assert "1 episodes ended at their step limit, 1 by a STOP away from the goal." in report
    assert "| airport-01 | 3 | 0.333 | 0.133 | 0.500 | 1 | 1 |" in report
    assert "| hospital-00 | 1 | 1.000 | 0.400 | 0.500 | 0 | 0 |" in report
    assert "By kind" not in report
    records.append(record("airport-02", True, "stop"))
    kinds = {"airport-01": "airport", "airport-02": "airport", "hospital-00": "hospital"}
    by_kind = summarize(records, kinds)
    assert by_kind["by_kind"]["airport"]["episodes"] == 4 and by_kind["by_kind"]["airport"]["sr"] == 0.5
    assert by_kind["by_kind"]["hospital"]["sr"] == 1.0
    by_kind.update(agent="x", split="val_seen", data="d", seconds=1.0, episodes_per_minute=1.0)
    assert "| kind | episodes |" in report_markdown(by_kind)
    # one kind among the scenes run, or a scene of no known kind, is no split
    assert "by_kind" not in summarize(records, {"airport-01": "airport", "airport-02": "airport"})


def test_an_offset_runs_other_episodes_and_a_folder_never_loses_finished_ones(
    tiny_dataset: Path, tmp_path: Path, capsys
) -> None:
    episodes = read_episodes(episodes_path(tiny_dataset, "val_seen"))
    room = len(episodes) // 3
    assert room >= 2, "the tiny preset's val_seen must hold at least six episodes"
    first = evaluate(_options(tiny_dataset, tmp_path / "o0", episodes=3, pictures=0))
    second = evaluate(_options(tiny_dataset, tmp_path / "o1", episodes=3, offset=1, pictures=0))
    ids0 = [r["episode_id"] for r in _lines(tmp_path / "o0")]
    ids1 = [r["episode_id"] for r in _lines(tmp_path / "o1")]
    assert ids1 == [episodes[(i * len(episodes)) // 3 + 1].episode_id for i in range(3)]
    assert not set(ids0) & set(ids1) and first["episodes"] == second["episodes"] == 3
    # The same folder asked for another selection: refused in one line, its records kept as they were.
    before = (tmp_path / "o0" / "episodes.jsonl").read_bytes()
    with pytest.raises(SignnavError, match="holds 3 finished episodes outside this selection"):
        evaluate(_options(tiny_dataset, tmp_path / "o0", episodes=3, offset=1, pictures=0))
    assert (tmp_path / "o0" / "episodes.jsonl").read_bytes() == before
    with pytest.raises(SignnavError, match="holds 2 finished episodes outside"):
        evaluate(_options(tiny_dataset, tmp_path / "o0", episodes=1, pictures=0))
    assert (tmp_path / "o0" / "episodes.jsonl").read_bytes() == before
    # Resumed with its own selection it goes on (nothing to run), and --overwrite starts it again.
    again = evaluate(_options(tiny_dataset, tmp_path / "o1", episodes=3, offset=1, pictures=0))
    assert again["sr"] == second["sr"] and [r["episode_id"] for r in _lines(tmp_path / "o1")] == ids1
    evaluate(_options(tiny_dataset, tmp_path / "o0", episodes=3, offset=1, pictures=0, overwrite=True))
    assert [r["episode_id"] for r in _lines(tmp_path / "o0")] == ids1
    with pytest.raises(SignnavError, match="offset needs episodes"):
        _options(tiny_dataset, tmp_path / "x", offset=1)
    with pytest.raises(SignnavError, match=f"offset {room} is out of range"):
        evaluate(_options(tiny_dataset, tmp_path / "x", episodes=3, offset=room))
    assert not (tmp_path / "x").exists()  # refused before anything was written
    args = ["eval", "--agent", "oracle", "--data", str(tiny_dataset), "--split", "val_seen"]
    code = main([*args, "--out", str(tmp_path / "y"), "--episodes", "3", "--offset", "-1", "--quiet"])
    assert code == 2
    assert "offset must be an integer >= 0" in capsys.readouterr().err
