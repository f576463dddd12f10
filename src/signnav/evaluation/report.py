"""What a person reads of an evaluation: ``report.md`` (the paper's metrics, Table II's layout when there are
distance bins) and top-down pictures of a sample of episodes (drawn by :mod:`signnav.viz.maps`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from signnav.evaluation.records import SUMMARY_KEYS
from signnav.fileio import atomic_write_bytes, make_folder
from signnav.machine import NOT_RECORDED, label

_HEADERS = ("SR", "NDTW", "SDTW", "NDTW 3m", "SDTW 3m", "SPL", "PL (m)", "NE (m)", "OSR", "RMSE (m)")


def report_markdown(summary: dict[str, Any]) -> str:
    """The report a person reads: the paper's metrics, and Table II's layout when there are distance bins."""
    thresholds = summary.get("dtw_thresholds_m", {"ndtw": 1.0, "ndtw_3m": 3.0})
    lines = [
        f"# {summary.get('agent')} on {summary.get('split')}",
        "",
        f"Data: `{summary.get('data')}`; {summary['episodes']} episodes"
        + (f" (each taken {summary['offset']} on)" if summary.get("offset") else "")
        + f", {summary['steps']} steps, "
        f"{summary.get('seconds')} s ({summary.get('episodes_per_minute')} episodes/min).",
        "",
        *_machines(summary.get("machines") or []),
        f"Noise profile: `{summary.get('noise', 'clean')}`; hint crop from the "
        f"{summary.get('crop_from', 'sensor')}; arrival mark as a hint: "
        f"{'yes' if summary.get('arrival_hint', True) else 'no'}.",
        "",
        "| " + " | ".join(_HEADERS) + " |",
        "| " + " | ".join("---" for _ in _HEADERS) + " |",
        "| " + " | ".join(_fmt(summary.get(k)) for k in SUMMARY_KEYS) + " |",
        "",
        f"NDTW and SDTW at d_th = {thresholds['ndtw']:g} m (the success distance, as Ilharco et al.) and at "
        f"{thresholds['ndtw_3m']:g} m (VLN-CE's). Step limit per episode: {_limits(summary)}. "
        f"{summary.get('ended_by_max_steps', 0)} episodes ended at their step limit"
        + (
            f", {summary['ended_by_wrong_stop']} by a STOP away from the goal."
            if "ended_by_wrong_stop" in summary
            else "."
        ),
    ]
    infinite = summary.get("nav_error_infinite", 0)
    if infinite:
        lines.append(
            f"NE is the mean of the finite errors; {infinite} episodes ended where the goal is unreachable."
        )
    bins = summary.get("by_distance")
    if bins:
        names = sorted(bins, key=float)  # summary.json's keys are text, sorted as text ("120.0" < "40.0")
        lines += [
            "",
            "## By reference length (the paper's Table II)",
            "",
            "| | " + " | ".join(f"{b} m" for b in names) + " |",
            "| --- | " + " | ".join("---" for _ in names) + " |",
            "| SR | " + " | ".join(_fmt(bins[b]["sr"]) for b in names) + " |",
            "| RMSE (m) | " + " | ".join(_fmt(bins[b]["trajectory_error_m"]) for b in names) + " |",
            "| episodes | " + " | ".join(str(bins[b]["episodes"]) for b in names) + " |",
        ]
    kinds = summary.get("by_kind")
    if kinds:
        lines += ["", "## By kind of building", "", *_scene_table(kinds, "kind")]
    scenes = summary.get("by_scene")
    if scenes and len(scenes) > 1:
        lines += ["", "## By scene", "", *_scene_table(scenes)]
    return "\n".join(lines) + "\n"


def _scene_table(scenes: dict[str, dict[str, Any]], what: str = "scene") -> list[str]:
    """SR, SPL, NDTW and how the episodes ended, per scene or per kind of building (where a policy fails
    is often one kind of building)."""
    rows = [
        f"| {what} | episodes | SR | SPL | NDTW | STOP away from the goal | step limit |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in sorted(scenes):
        s = scenes[name]
        rows.append(
            f"| {name} | {s['episodes']} | {_fmt(s.get('sr'))} | {_fmt(s.get('spl'))} | "
            f"{_fmt(s.get('ndtw'))} | {s.get('ended_by_wrong_stop', '-')} | "
            f"{s.get('ended_by_max_steps', '-')} |"
        )
    return rows


def _limits(summary: dict[str, Any]) -> str:
    low_high = summary.get("max_steps_range")
    if not low_high:
        return "-"
    return f"{low_high[0]}" if low_high[0] == low_high[1] else f"{low_high[0]} to {low_high[1]}"


def _machines(machines: list[dict[str, Any]]) -> list[str]:
    """A line naming the machines that ran the episodes (a learned agent's figures depend a little on the
    CPU: :mod:`signnav.machine`)."""
    if not machines:
        return []
    names = [
        f"{label(m)}, {m.get('cpus')} CPUs, torch {m.get('torch')}"
        if m.get("cpu") != NOT_RECORDED
        else "a machine not recorded"
        for m in machines
    ]
    return [f"Ran on: {'; then '.join(names)}.", ""]


def _fmt(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def write_pictures(out: Path, dataset: Any, records: list[dict[str, Any]], split: str, count: int) -> None:
    """Top-down pictures of ``count`` episodes spread over the run: the agent's path over the reference
    path."""
    from signnav.sim.simulator import SimConfig
    from signnav.viz.maps import route_picture, topdown_map

    folder = make_folder(out / "pictures", "pictures folder")
    episodes = {e.episode_id: e for e in dataset.episodes(split)}
    picks = [records[int(i)] for i in np.linspace(0, len(records) - 1, min(count, len(records)))]
    maps: dict[str, Any] = {}
    for record in picks:
        episode = episodes[record["episode_id"]]
        if episode.scene_id not in maps:
            assets = dataset.assets(episode.scene_id, SimConfig())
            maps[episode.scene_id] = topdown_map(assets.scene, assets.grid, 0.05)
        verdict = "success" if record["success"] else "fail"
        caption = f"{record['scene_id']} #{record['episode_id']} {verdict} ndtw {record['ndtw']:.2f}"
        png = route_picture(
            maps[episode.scene_id],
            np.asarray(episode.reference_path),
            np.asarray(record["path"]),
            np.asarray(episode.goal.position),
            episode.goal.radius,
            np.asarray(episode.start_position),
            caption,
        )
        atomic_write_bytes(folder / f"episode-{record['episode_id']:05d}.png", png)
