"""``signnav compare``: evaluation folders set side by side, episode by episode.

Two agents run on the same episodes differ by less than their figures' spread suggests, because most
episodes are as easy or as hard for both: pairing by episode takes that shared part out. For each folder
after the first (the baseline), over the episodes both ran:

- every metric's mean in both and the mean of the paired differences, with its 95 % interval (Student's t
  over the per-episode differences);
- for success, McNemar's test: the episodes only one of the two reached, ``z = (b - c) / sqrt(b + c)``
  and the exact two-sided p (a binomial test of ``b`` in ``b + c`` at one half). Only these discordant
  episodes say which agent is better; a difference in SR whose z is under 2 is within the spread.

The folders must have run the same episodes: the same split, and for every episode id both ran, the same
scene and reference path length (another dataset, or another seed's episodes, is refused).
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

    Returns ``{"baseline": name, "split": split, "runs": [...]}``, one entry per folder after the first:
    its ``name`` (the folder's name), ``episodes`` (the episodes both ran), ``only_baseline`` and
    ``only_run`` (episodes one of the two ran and the other did not, left out), ``metrics`` (per column of
    :data:`METRICS`: ``baseline``, ``run``, ``diff``, ``ci95``: the run minus the baseline, and
    ``episodes``, fewer than the run's where a navigation error is infinite in either),
    ``mcnemar`` (``baseline_only`` and ``run_only`` successes, ``z``, ``p``) and ``by_scene`` (per scene:
    episodes, the baseline's SR, the run's SR).

    Raises:
        SignnavError: fewer than two folders, a folder that is not an evaluation, folders of other splits
            or other episodes, or no episode in common.
    """
    if len(folders) < 2:
        raise SignnavError("compare needs at least two evaluation folders (the first is the baseline)")
    runs = [_read_run(folder) for folder in folders]
    names = _names([Path(folder) for folder in folders])
    base = runs[0]
    out = []
    for name, run in zip(names[1:], runs[1:], strict=True):
        if run["split"] != base["split"]:
            raise SignnavError(
                f"{name} ran {run['split']!r} and {names[0]} ran {base['split']!r}: not the same episodes"
            )
        out.append(_compare(names[0], base, name, run))
    return {"baseline": names[0], "split": base["split"], "runs": out}


def markdown(result: dict[str, Any]) -> str:
    """The comparison as Markdown: one table of each run's paired differences, then McNemar's counts."""
    base = result["baseline"]
    head = f"Paired against `{base}` ({result['split']}): the run's mean, and the run minus `{base}` "
    lines = [head + "with its 95 % interval.", ""]
    columns = [column for _, column in METRICS]
    lines.append("| run | episodes | " + " | ".join(columns) + " |")
    lines.append("| --- | --- | " + " | ".join("---" for _ in columns) + " |")
    first = result["runs"][0]
    lines.append(
        f"| {base} | {first['episodes']} | "
        + " | ".join(f"{first['metrics'][c]['baseline']:.3f}" for c in columns)
        + " |"
    )
    for run in result["runs"]:
        cells = []
        for column in columns:
            m = run["metrics"][column]
            cells.append(f"{m['run']:.3f} ({m['diff']:+.3f} ± {m['ci95']:.3f})")
        lines.append(f"| {run['name']} | {run['episodes']} | " + " | ".join(cells) + " |")
    lines += ["", f"| run | reached only by `{base}` | reached only by the run | McNemar z | p |"]
    lines.append("| --- | --- | --- | --- | --- |")
    for run in result["runs"]:
        t = run["mcnemar"]
        counts = f"{t['baseline_only']} | {t['run_only']} | {t['z']:+.2f} | {t['p']:.3g}"
        lines.append(f"| {run['name']} | {counts} |")
    for run in result["runs"]:
        if run["only_baseline"] or run["only_run"]:
            lines.append(
                f"\n{run['name']}: {run['only_baseline']} episodes only in `{base}` and "
                f"{run['only_run']} only in the run are left out."
            )
    return "\n".join(lines) + "\n"


def _read_run(folder: str | Path) -> dict[str, Any]:
    path = Path(folder)
    if not path.is_dir():
        raise SignnavError(f"{folder}: no such evaluation folder")
    records = {int(r["episode_id"]): r for r in read_records(path)}
    if not records:
        raise SignnavError(f"{folder}: its episodes.jsonl holds no finished episode")
    config_path = path / "config.json"
    if not config_path.is_file():
        raise SignnavError(f"{folder}: no config.json here (not a `signnav eval --out` folder)")
    config = read_json_object(config_path, "evaluation config")
    split = config.get("split")
    if not isinstance(split, str):
        raise SignnavError(f"{config_path}: names no split")
    return {"records": records, "split": split}


def _names(paths: list[Path]) -> list[str]:
    """Each folder's name, or its path where two folders share a name."""
    names = [path.name or str(path) for path in paths]
    if len(set(names)) < len(names):
        names = [str(path) for path in paths]
    return names


def _compare(base_name: str, base: dict[str, Any], name: str, run: dict[str, Any]) -> dict[str, Any]:
    a, b = base["records"], run["records"]
    common = sorted(set(a) & set(b))
    if not common:
        raise SignnavError(f"{name} and {base_name} have no episode in common")
    for i in common:
        same = a[i]["scene_id"] == b[i]["scene_id"] and math.isclose(
            float(a[i]["reference_length_m"]), float(b[i]["reference_length_m"]), abs_tol=1e-3
        )
        if not same:
            raise SignnavError(
                f"{name}: episode {i} is not {base_name}'s episode {i} (another dataset or seed?)"
            )
    metrics = {}
    for field, column in METRICS:
        # An infinite navigation error (an end where the goal cannot be reached) is recorded as null: the
        # pairs with one are left out of that metric, as the summary's mean leaves them out.
        pairs = [(a[i][field], b[i][field]) for i in common]
        pairs = [(float(x), float(y)) for x, y in pairs if x is not None and y is not None]
        x, y = (
            (np.array(v, dtype=np.float64) for v in zip(*pairs, strict=True)) if pairs else (np.zeros(0),) * 2
        )
        metrics[column] = {
            "baseline": float(x.mean()) if pairs else math.nan,
            "run": float(y.mean()) if pairs else math.nan,
            "diff": float((y - x).mean()) if pairs else math.nan,
            "ci95": _half_interval(y - x),
            "episodes": len(pairs),
        }
    won = sum(bool(b[i]["success"]) and not bool(a[i]["success"]) for i in common)
    lost = sum(bool(a[i]["success"]) and not bool(b[i]["success"]) for i in common)
    by_scene: dict[str, list[float]] = {}
    for i in common:
        row = by_scene.setdefault(str(a[i]["scene_id"]), [0, 0.0, 0.0])
        row[0] += 1
        row[1] += float(bool(a[i]["success"]))
        row[2] += float(bool(b[i]["success"]))
    return {
        "name": name,
        "episodes": len(common),
        "only_baseline": len(set(a) - set(b)),
        "only_run": len(set(b) - set(a)),
        "metrics": metrics,
        "mcnemar": _mcnemar(lost, won),
        "by_scene": {
            scene: {"episodes": n, "baseline_sr": s / n, "run_sr": t / n}
            for scene, (n, s, t) in sorted(by_scene.items())
        },
    }


def _half_interval(diffs: np.ndarray) -> float:
    """Half the width of the 95 % interval of the mean of ``diffs`` (Student's t); 0 for one value or
    none that differ."""
    from scipy import stats

    n = len(diffs)
    if n < 2:
        return 0.0
    spread = float(diffs.std(ddof=1))
    return float(stats.t.ppf(0.975, n - 1) * spread / math.sqrt(n))


def _mcnemar(baseline_only: int, run_only: int) -> dict[str, Any]:
    from scipy import stats

    discordant = baseline_only + run_only
    if discordant == 0:
        return {"baseline_only": 0, "run_only": 0, "z": 0.0, "p": 1.0}
    z = (run_only - baseline_only) / math.sqrt(discordant)
    p = float(stats.binomtest(run_only, discordant, 0.5).pvalue)
    return {"baseline_only": baseline_only, "run_only": run_only, "z": z, "p": min(p, 1.0)}
