"""One record per episode (its metrics, its path, why it ended) and the summary of many.

NDTW and SDTW are reported at two thresholds side by side: d_th = 1 m, the success distance, as Ilharco et
al. set it (``ndtw``, ``sdtw``), and VLN-CE's 3 m (``ndtw_3m``, ``sdtw_3m``). The navigation error is the
geodesic distance from where the agent ended to the goal; an agent that ends where the goal cannot be
reached from has an infinite error: its record holds ``null`` and ``nav_error_infinite: true``, the mean is
taken over the finite ones, and the summary counts the others (``nav_error_infinite``) so that the mean is
never read without them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from signnav import metrics
from signnav.episodes.format import Episode

DTW_THRESHOLDS_M = {"": 1.0, "_3m": 3.0}  # key suffix -> d_th (m)
SUMMARY_KEYS = (
    "sr",
    "ndtw",
    "sdtw",
    "ndtw_3m",
    "sdtw_3m",
    "spl",
    "path_length_m",
    "nav_error_m",
    "oracle_sr",
    "trajectory_error_m",
)
RECORD_FIELDS = (
    "episode_id",
    "scene_id",
    "success",
    "oracle_success",
    "ndtw",
    "sdtw",
    "ndtw_3m",
    "sdtw_3m",
    "spl",
    "path_length_m",
    "nav_error_m",
    "trajectory_error_m",
    "reference_length_m",
    "steps",
    "max_steps",
    "end",
    "path",
)


def episode_record(episode: Episode, rollout: Any, seconds: float) -> dict[str, Any]:
    """One line of ``episodes.jsonl``: the episode's metrics, its path and why it ended."""
    path = metrics.clean_path(rollout.positions[:, :2])
    reference = np.asarray(episode.reference_path, dtype=np.float64)[:, :2]
    goal = np.asarray(episode.goal.position, dtype=np.float64)[:2]
    radius = float(episode.goal.radius)
    succeeded = metrics.success(rollout.stopped, path[-1], goal, radius)
    length = metrics.path_length(path)
    error = float(rollout.distance_to_goal)
    record = {
        "episode_id": int(episode.episode_id),
        "scene_id": episode.scene_id,
        "destination": episode.goal.place,
        "geodesic_distance_m": round(float(episode.geodesic_distance), 3),
        "reference_length_m": round(float(metrics.path_length(reference)), 3),
        "success": bool(succeeded),
        "oracle_success": bool(metrics.oracle_success(path, goal, radius)),
    }
    for suffix, threshold in DTW_THRESHOLDS_M.items():
        record[f"ndtw{suffix}"] = round(metrics.ndtw(path, reference, threshold), 5)
        record[f"sdtw{suffix}"] = round(metrics.sdtw(path, reference, succeeded, threshold), 5)
    record.update(
        {
            "spl": round(metrics.spl(succeeded, float(episode.geodesic_distance), length), 5),
            "path_length_m": round(length, 3),
            "nav_error_m": round(error, 3) if math.isfinite(error) else None,
            "nav_error_infinite": not math.isfinite(error),
            "trajectory_error_m": round(metrics.trajectory_error(path, reference), 4),
            "steps": len(rollout.actions),
            "max_steps": int(rollout.max_steps),
            "collisions": int(rollout.collisions),
            "end": rollout.end,
            "seconds": round(seconds, 3),
            "path": np.round(path, 3).tolist(),
        }
    )
    if "distance_bin" in episode.info:
        record["distance_bin"] = episode.info["distance_bin"]
    return record


def summarize(records: list[dict[str, Any]], kinds: dict[str, str] | None = None) -> dict[str, Any]:
    """The means of the metrics over ``records``, per scene, per distance bin where there are bins, and per
    kind of building where ``kinds`` (scene id to kind) gives more than one kind to the scenes run."""
    summary = _means(records)
    summary["dtw_thresholds_m"] = {f"ndtw{s}": t for s, t in DTW_THRESHOLDS_M.items()}
    limits = [r["max_steps"] for r in records if r.get("max_steps") is not None]
    if limits:
        summary["max_steps_range"] = [int(min(limits)), int(max(limits))]
    scenes = sorted({r["scene_id"] for r in records})
    summary["by_scene"] = {s: _means([r for r in records if r["scene_id"] == s]) for s in scenes}
    kinds = kinds or {}
    named = sorted({kinds[s] for s in scenes if s in kinds})
    if len(named) > 1:
        summary["by_kind"] = {k: _means([r for r in records if kinds.get(r["scene_id"]) == k]) for k in named}
    bins = sorted({r["distance_bin"] for r in records if "distance_bin" in r})
    if bins:
        summary["by_distance"] = {
            str(b): _means([r for r in records if r.get("distance_bin") == b]) for b in bins
        }
    return summary


def _means(records: list[dict[str, Any]]) -> dict[str, Any]:
    if not records:
        return {"episodes": 0, "steps": 0}

    def mean(key: str) -> float:
        values = [float(r[key]) for r in records if r.get(key) is not None]
        return round(float(np.mean(values)), 4) if values else float("nan")

    means = {"episodes": len(records), "steps": int(sum(r["steps"] for r in records))}
    for key in SUMMARY_KEYS:
        means[key] = mean({"sr": "success", "oracle_sr": "oracle_success"}.get(key, key))
    means["nav_error_infinite"] = int(sum(r.get("nav_error_m") is None for r in records))
    means["reference_length_m"] = mean("reference_length_m")
    means["ended_by_max_steps"] = int(sum(r["end"] == "max_steps" for r in records))
    means["ended_by_wrong_stop"] = int(sum(r["end"] == "stop" and not r["success"] for r in records))
    return means
