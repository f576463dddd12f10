"""``signnav compare``: evaluation folders set side by side, episode by episode.

Two agents run on the same episodes differ by less than their figures' spread suggests, because most
episodes are as easy or as hard for both: pairing by episode takes that shared part out. Over the episodes
every folder ran, for each folder after the first (the baseline):

- every metric's mean and the mean of its paired differences from the baseline (the run minus the
  baseline), with its 95 % interval (Student's t over the per-episode differences);
- for success, McNemar's test on the discordant episodes: ``c`` reached by the baseline only, ``b`` by the
  run only, ``z = (b - c) / sqrt(b + c)`` (the direction and size) and the exact two-sided p of a binomial
  test of ``b`` in ``b + c`` at one half. Read the p: with few discordant episodes a z of 2 is not rare
  (0 against 4 gives z 2.0 and p 0.125). Several runs against one baseline are several tests; the p of
  each is not adjusted for the others.

A navigation error is infinite where an episode ends where the goal cannot be reached (recorded as null);
its mean is taken over the episodes where it is finite in every folder, and each folder's count of
infinite ones is given, as the summary gives it (``nav_error_infinite``).

The folders must have run the same episodes: the same split, and for every episode id two of them ran, the
same scene and reference path length (another dataset is refused). Episodes that not every folder ran are
left out, and counted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from signnav.errors import SignnavError
from signnav.evaluation.runfolder import read_records
from signnav.fileio import read_json_object

# (record field, column name): the metrics compared, success first.
METRICS = (
    ("success", "sr"),
    ("ndtw", "ndtw"),
    ("sdtw", "sdtw"),
    ("ndtw_3m", "ndtw_3m"),
    ("sdtw_3m", "sdtw_3m"),
    ("spl", "spl"),
    ("nav_error_m", "nav_error_m"),
)


def compare_runs(folders: Sequence[str | Path]) -> dict[str, Any]:
    """The paired comparison of evaluation folders (``signnav eval --out``), each against the first.

    Returns ``{"baseline": ..., "split": ..., "episodes": ..., "left_out": {name: n}, "runs": [...]}``:
    ``episodes`` every folder ran (the ones compared), ``left_out`` each folder's episodes outside them,
    ``baseline`` the first folder's ``name``, ``means`` (per column of :data:`METRICS`) and
    ``nav_error_infinite``; then one entry per later folder, with those three and ``diffs`` (per column:
    ``diff``, the run minus the baseline, ``ci95``, half its 95 % interval, and ``episodes``, fewer than
    all for ``nav_error_m`` where it is infinite in some folder), ``mcnemar`` (``baseline_only`` and
    ``run_only`` successes, ``z``, ``p``) and ``by_scene`` (per scene: episodes, the baseline's SR, the
    run's SR). A mean or interval with no episode to take it over is None.

    Raises:
        SignnavError: fewer than two folders, one folder given twice, a folder that is not an evaluation,
            folders of other splits or other episodes, or no episode that every folder ran.
    """
    if len(folders) < 2:
        raise SignnavError("compare needs at least two evaluation folders (the first is the baseline)")
    paths = [Path(folder) for folder in folders]
    resolved = [path.resolve() for path in paths]
    for i, path in enumerate(resolved):
        if path in resolved[:i]:
            raise SignnavError(f"{folders[i]} is given twice; compare each folder once")
    runs = [_read_run(folder) for folder in folders]
    names = _names(resolved)
    for name, run in zip(names[1:], runs[1:], strict=True):
        if run["split"] != runs[0]["split"]:
            raise SignnavError(
                f"{name} ran {run['split']!r} and {names[0]} ran {runs[0]['split']!r}: not the same episodes"
            )
    _check_same_episodes(names, runs)
    common = sorted(set.intersection(*(set(run["records"]) for run in runs)))
    if not common:
        raise SignnavError(f"{', '.join(names)}: no episode that every folder ran")
    columns = {field: [[run["records"][i][field] for i in common] for run in runs] for field, _ in METRICS}
    base = runs[0]["records"]
    out = []
    for k, (name, run) in enumerate(zip(names[1:], runs[1:], strict=True), start=1):
        diffs = {}
        for field, column in METRICS:
            x, y = _finite_pairs(columns[field], 0, k)
            diffs[column] = {
                "diff": _mean(y - x),
                "ci95": _half_interval(y - x),
                "episodes": len(x),
            }
        other = run["records"]
        won = sum(bool(other[i]["success"]) and not bool(base[i]["success"]) for i in common)
        lost = sum(bool(base[i]["success"]) and not bool(other[i]["success"]) for i in common)
        out.append(
            {
                **_summary(name, columns, k),
                "diffs": diffs,
                "mcnemar": _mcnemar(lost, won),
                "by_scene": _by_scene(base, other, common),
            }
        )
    return {
        "baseline": _summary(names[0], columns, 0),
        "split": runs[0]["split"],
        "episodes": len(common),
        "left_out": {name: len(run["records"]) - len(common) for name, run in zip(names, runs, strict=True)},
        "runs": out,
    }


def markdown(result: dict[str, Any]) -> str:
    """The comparison as Markdown: each folder's means with the run minus the baseline and its 95 %
    interval, then McNemar's test, then what was left out."""
    base = result["baseline"]["name"]
    columns = [column for _, column in METRICS]
    lines = [
        f"{result['episodes']} {result['split']} episodes, paired against `{base}`: each run's mean, then "
        f"the run minus `{base}` with its 95 % interval.",
        "",
        "| run | " + " | ".join(columns) + " |",
        "| --- | " + " | ".join("---" for _ in columns) + " |",
        f"| {base} | " + " | ".join(_number(result["baseline"]["means"][c]) for c in columns) + " |",
    ]
    for run in result["runs"]:
        diffs = run["diffs"]
        cells = [
            f"{_number(run['means'][c])} ({_signed(diffs[c]['diff'])} ± {_number(diffs[c]['ci95'])})"
            for c in columns
        ]
        lines.append(f"| {run['name']} | " + " | ".join(cells) + " |")
    lines += ["", f"| run | reached only by `{base}` | reached only by the run | McNemar z | exact p |"]
    lines.append("| --- | --- | --- | --- | --- |")
    for run in result["runs"]:
        t = run["mcnemar"]
        lines.append(
            f"| {run['name']} | {t['baseline_only']} | {t['run_only']} | {t['z']:+.2f} | {t['p']:.3g} |"
        )
    notes = []
    infinite = {r["name"]: r["nav_error_infinite"] for r in [result["baseline"], *result["runs"]]}
    if any(infinite.values()):
        counted = result["runs"][0]["diffs"]["nav_error_m"]["episodes"]
        listed = ", ".join(f"{name} {n}" for name, n in infinite.items())
        notes.append(f"Infinite navigation errors (left out of nav_error_m, taken over {counted}): {listed}.")
    left = {name: n for name, n in result["left_out"].items() if n}
    if left:
        listed = ", ".join(f"{name} {n}" for name, n in left.items())
        notes.append(f"Episodes not every folder ran, left out: {listed}.")
    return "\n".join(lines + ([""] + notes if notes else [])) + "\n"


def _read_run(folder: str | Path) -> dict[str, Any]:
    path = Path(folder)
    if not path.exists():
        raise SignnavError(f"{folder}: no such evaluation folder")
    if not path.is_dir():
        raise SignnavError(f"{folder} is not a folder (give a `signnav eval --out` folder)")
    records = {int(r["episode_id"]): r for r in read_records(path)}
    if not records:
        raise SignnavError(f"{folder}: its episodes.jsonl holds no finished episode")
    config_path = path / "config.json"
    if not config_path.is_file():
        raise SignnavError(f"{folder}: no config.json here (not a `signnav eval --out` folder)")
    split = read_json_object(config_path, "evaluation config").get("split")
    if not isinstance(split, str):
        raise SignnavError(f"{config_path}: names no split")
    return {"records": records, "split": split}


def _names(paths: list[Path]) -> list[str]:
    """Each folder's name, or, where two folders share a name, the path of those two."""
    names = [path.name or str(path) for path in paths]
    return [str(path) if names.count(name) > 1 else name for name, path in zip(names, paths, strict=True)]


def _check_same_episodes(names: list[str], runs: list[dict[str, Any]]) -> None:
    """Every episode id that two folders ran is the same episode: the same scene and reference length."""
    seen: dict[int, tuple[str, dict[str, Any]]] = {}
    for name, run in zip(names, runs, strict=True):
        for i, record in run["records"].items():
            if i not in seen:
                seen[i] = (name, record)
                continue
            first, earlier = seen[i]
            same = record["scene_id"] == earlier["scene_id"] and math.isclose(
                float(record["reference_length_m"]), float(earlier["reference_length_m"]), abs_tol=1e-3
            )
            if not same:
                raise SignnavError(f"{name}: episode {i} is not {first}'s episode {i} (another dataset?)")


def _summary(name: str, columns: dict[str, list[list[Any]]], k: int) -> dict[str, Any]:
    """Folder ``k``'s name, its means over the compared episodes (the navigation error's over those where it
    is finite in every folder) and its count of infinite navigation errors."""
    means = {}
    for field, column in METRICS:
        values, _ = _finite_pairs(columns[field], k, k)
        means[column] = _mean(values)
    infinite = sum(value is None for value in columns["nav_error_m"][k])
    return {"name": name, "means": means, "nav_error_infinite": infinite}


def _finite_pairs(values: list[list[Any]], j: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Folders ``j``'s and ``k``'s values over the episodes where no folder's is null (infinite)."""
    keep = [n for n in range(len(values[0])) if all(v[n] is not None for v in values)]
    return (np.array([float(values[m][n]) for n in keep], dtype=np.float64) for m in (j, k))


def _by_scene(base: dict, other: dict, common: list[int]) -> dict[str, dict[str, Any]]:
    rows: dict[str, list[float]] = {}
    for i in common:
        row = rows.setdefault(str(base[i]["scene_id"]), [0, 0.0, 0.0])
        row[0] += 1
        row[1] += float(bool(base[i]["success"]))
        row[2] += float(bool(other[i]["success"]))
    return {
        scene: {"episodes": n, "baseline_sr": s / n, "run_sr": t / n}
        for scene, (n, s, t) in sorted(rows.items())
    }


def _mean(values: np.ndarray) -> float | None:
    return float(values.mean()) if len(values) else None


def _half_interval(diffs: np.ndarray) -> float | None:
    """Half the width of the 95 % interval of the mean of ``diffs`` (Student's t); None for fewer than two
    values (no interval can be had)."""
    from scipy import stats

    n = len(diffs)
    if n < 2:
        return None
    return float(stats.t.ppf(0.975, n - 1) * diffs.std(ddof=1) / math.sqrt(n))


def _mcnemar(baseline_only: int, run_only: int) -> dict[str, Any]:
    from scipy import stats

    discordant = baseline_only + run_only
    if discordant == 0:
        return {"baseline_only": 0, "run_only": 0, "z": 0.0, "p": 1.0}
    z = (run_only - baseline_only) / math.sqrt(discordant)
    p = float(stats.binomtest(run_only, discordant, 0.5).pvalue)
    return {"baseline_only": baseline_only, "run_only": run_only, "z": z, "p": p}


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def _signed(value: float | None) -> str:
    return "-" if value is None else f"{value:+.3f}"
