"""``signnav eval``: run an agent over a split and measure it as the paper does.

Writes into ``OUT``:

- ``episodes.jsonl``: one line per episode, its metrics, its path and why it ended; appended as episodes
  finish, so an interrupted run resumes without redoing or losing any (the same command again);
- ``summary.json``: the means (``sr``, ``ndtw``, ``sdtw``, ``spl``, ``path_length_m``, ``nav_error_m``,
  ``oracle_sr``, ``trajectory_error_m``), counts and time, the same per scene (``by_scene``), and per
  reference-length bin when the split has long-horizon episodes (``info["distance_bin"]``);
- ``report.md``: the tables a person reads;
- ``pictures/``: top-down pictures of a sample of episodes, the agent's path over the reference path.

Episodes run over ``workers`` local processes, or over a Ray cluster (``ray="local"`` starts one here). Each
episode's result depends only on the episode, the agent and the seed, so results do not depend on the worker
count; ``episodes.jsonl`` is rewritten in episode order when the run completes.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from signnav.episodes.format import Episode, atomic_write_bytes
from signnav.errors import SignnavError
from signnav.evaluation import metrics

RUN_FILE = "run.json"
EPISODES_FILE = "episodes.jsonl"
SUMMARY_KEYS = (
    "sr",
    "ndtw",
    "sdtw",
    "spl",
    "path_length_m",
    "nav_error_m",
    "oracle_sr",
    "trajectory_error_m",
)
CHUNK = 8


@dataclass(frozen=True)
class EvalOptions:
    """What to run. ``checkpoint`` is handed to agents that take one (learned policies). ``max_steps`` None
    allows 500 actions, or more on a split with long reference paths (:func:`default_max_steps`)."""

    agent: str
    data: str
    split: str
    out: str
    episodes: int | None = None
    checkpoint: str | None = None
    workers: int = 1
    ray: str | None = None
    seed: int = 0
    max_steps: int | None = None
    width: int = 128
    renderer: str = "fast"
    pictures: int = 8
    progress: bool = True
    overwrite: bool = False

    def run_key(self) -> dict[str, Any]:
        """What must match for a run to resume an earlier one in the same folder."""
        keep = ("agent", "data", "split", "checkpoint", "seed", "max_steps", "width", "renderer")
        return {k: getattr(self, k) for k in keep}


def evaluate(options: EvalOptions) -> dict[str, Any]:
    """Run the evaluation (see the module) and return the summary."""
    from signnav.agents import make_agent
    from signnav.env.data import Dataset

    if options.workers < 1:
        raise SignnavError(f"--workers must be at least 1, got {options.workers}")
    if options.episodes is not None and options.episodes < 1:
        raise SignnavError(f"--episodes must be at least 1, got {options.episodes}")
    make_agent(
        options.agent, **_agent_kwargs(options)
    )  # a bad name or checkpoint fails here, before any work
    dataset = Dataset(options.data)
    episodes = dataset.episodes(options.split)
    if options.episodes is not None and options.episodes < len(episodes):
        # Spread evenly over the split (its episodes are grouped by scene), so a subset samples every scene.
        episodes = [episodes[(i * len(episodes)) // options.episodes] for i in range(options.episodes)]
    if options.max_steps is None:
        options = replace(options, max_steps=default_max_steps(episodes))
    elif options.max_steps < 1:
        raise SignnavError(f"--max-steps must be at least 1, got {options.max_steps}")
    out = Path(options.out)
    done = _prepare(out, options)
    todo = [e for e in episodes if e.episode_id not in done]
    start = time.perf_counter()
    with open(out / EPISODES_FILE, "a", encoding="utf-8") as log:
        for record in _progress(_run(options, todo), len(episodes), len(done), options.progress):
            log.write(json.dumps(record, separators=(",", ":")) + "\n")
            log.flush()
            done[record["episode_id"]] = record
    run_seconds = time.perf_counter() - start
    seconds = run_seconds + float(_read_run(out).get("seconds", 0.0))
    records = [done[e.episode_id] for e in episodes]
    _write_sorted(out, records)
    summary = summarize(records)
    summary.update(
        agent=options.agent,
        split=options.split,
        data=str(options.data),
        checkpoint=options.checkpoint,
        seconds=round(seconds, 2),
        episodes_per_minute=round(60.0 * len(todo) / max(run_seconds, 1e-9), 2) if todo else None,
        workers=options.workers if options.ray is None else f"ray:{options.ray}",
        max_steps=options.max_steps,
    )
    _save_json(out / "summary.json", summary)
    _save_run(out, options, seconds)
    atomic_write_bytes(out / "report.md", report_markdown(summary).encode())
    if options.pictures:
        _pictures(out, dataset, records, options.split, options.pictures)
    return summary


def default_max_steps(episodes: list[Episode]) -> int:
    """500 actions (VLN-CE's limit), or six actions per 0.25 m of the longest reference path if that is more."""
    longest = max((e.reference_length_m for e in episodes), default=0.0)
    return max(500, int(math.ceil(6.0 * longest / 0.25)))


def _agent_kwargs(options: EvalOptions) -> dict[str, Any]:
    kwargs: dict[str, Any] = {}
    if options.checkpoint is not None:
        if not Path(options.checkpoint).is_file():
            raise SignnavError(f"{options.checkpoint}: no such checkpoint file")
        kwargs["checkpoint"] = options.checkpoint
    if options.agent == "random":
        kwargs["seed"] = options.seed
    return kwargs


# -- the run folder ------------------------------------------------------------------------------------------


def _prepare(out: Path, options: EvalOptions) -> dict[int, dict[str, Any]]:
    """Create ``out`` or resume it: the finished episodes of an earlier run of the same evaluation."""
    out.mkdir(parents=True, exist_ok=True)
    log = out / EPISODES_FILE
    earlier = _read_run(out)
    if options.overwrite:
        log.unlink(missing_ok=True)
        earlier = {}
    elif earlier and earlier.get("key") != options.run_key():
        raise SignnavError(
            f"{out}: holds another evaluation ({earlier.get('key')}); use another --out or --overwrite"
        )
    elif not earlier and log.exists() and log.stat().st_size:
        raise SignnavError(f"{out}: has {EPISODES_FILE} but no {RUN_FILE}; use another --out or --overwrite")
    _save_run(out, options, float(earlier.get("seconds", 0.0)))
    done: dict[int, dict[str, Any]] = {}
    if log.exists():
        lines = log.read_text(encoding="utf-8").splitlines()
        for line in lines:
            try:
                record = json.loads(line)
                done[int(record["episode_id"])] = record
            except (ValueError, KeyError, TypeError):
                continue  # a line cut short by an interruption: that episode runs again
        # Drop a torn last line so that new lines start clean.
        text = "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in done.values())
        atomic_write_bytes(log, text.encode())
    return done


def _read_run(out: Path) -> dict[str, Any]:
    path = out / RUN_FILE
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except ValueError:
        raise SignnavError(f"{path}: corrupt run file; use --overwrite") from None


def _save_run(out: Path, options: EvalOptions, seconds: float) -> None:
    _save_json(
        out / RUN_FILE, {"key": options.run_key(), "options": asdict(options), "seconds": round(seconds, 3)}
    )


def _save_json(path: Path, data: Any) -> None:
    atomic_write_bytes(path, (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())


def _write_sorted(out: Path, records: list[dict[str, Any]]) -> None:
    text = "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in records)
    atomic_write_bytes(out / EPISODES_FILE, text.encode())


def _progress(
    records: Iterator[dict[str, Any]], total: int, done: int, show: bool
) -> Iterator[dict[str, Any]]:
    if not show:
        yield from records
        return
    from tqdm import tqdm

    with tqdm(total=total, initial=done, unit="episode", desc="eval", dynamic_ncols=True) as bar:
        for record in records:
            bar.update(1)
            yield record


# -- running episodes ----------------------------------------------------------------------------------------


def _chunks(options: EvalOptions, episodes: list[Episode]) -> list[tuple[EvalOptions, list[int]]]:
    """Episode ids in chunks of one scene each, so that a worker loads a scene once per chunk."""
    by_scene: dict[str, list[int]] = {}
    for episode in episodes:
        by_scene.setdefault(episode.scene_id, []).append(episode.episode_id)
    chunks = []
    for ids in by_scene.values():
        for i in range(0, len(ids), CHUNK):
            chunks.append((options, ids[i : i + CHUNK]))
    return chunks


def _run(options: EvalOptions, episodes: list[Episode]) -> Iterator[dict[str, Any]]:
    if not episodes:
        return
    chunks = _chunks(options, episodes)
    if options.ray is not None:
        yield from _run_ray(options, chunks)
    elif options.workers == 1:
        for chunk in chunks:
            yield from run_chunk(chunk)
    else:
        context = multiprocessing.get_context("spawn")
        with context.Pool(options.workers, initializer=_worker_init) as pool:
            for records in pool.imap_unordered(run_chunk, chunks):
                yield from records


def _worker_init() -> None:
    import numba

    numba.set_num_threads(1)


_WORKER: dict[str, Any] = {}


def run_chunk(job: tuple[EvalOptions, list[int]]) -> list[dict[str, Any]]:
    """Run episodes ``ids`` (one worker's share) and return their records."""
    options, ids = job
    from signnav.agents import make_agent
    from signnav.env.signnav_env import SignNavEnv
    from signnav.evaluation.rollout import run_episode

    key = (options.data, options.split, options.max_steps, options.width, options.renderer)
    if _WORKER.get("key") != key:
        _WORKER["env"] = SignNavEnv(
            options.data,
            split=options.split,
            max_steps=options.max_steps,
            width=options.width,
            renderer=options.renderer,
            max_scenes=2,
        )
        _WORKER["key"] = key
    env = _WORKER["env"]
    agent = make_agent(options.agent, **_agent_kwargs(options))
    by_id = {e.episode_id: e for e in env.episode_list}
    records = []
    for episode_id in ids:
        started = time.perf_counter()
        rollout = run_episode(env, agent, episode_id, seed=options.seed)
        records.append(episode_record(by_id[episode_id], rollout, time.perf_counter() - started))
    return records


def _run_ray(options: EvalOptions, chunks: list) -> Iterator[dict[str, Any]]:
    try:
        import ray
    except ImportError:
        raise SignnavError("--ray needs Ray: pip install 'signnav[ray]' (or pip install ray)") from None
    if not ray.is_initialized():
        if options.ray == "local":
            ray.init(num_cpus=options.workers, include_dashboard=False, log_to_driver=False)
        else:
            try:
                ray.init(address=options.ray, include_dashboard=False, log_to_driver=False)
            except (ConnectionError, ValueError, RuntimeError) as error:
                raise SignnavError(f"cannot reach the Ray cluster at {options.ray}: {error}") from None
    remote = ray.remote(num_cpus=1)(run_chunk)
    pending = [remote.remote(chunk) for chunk in chunks]
    while pending:
        finished, pending = ray.wait(pending, num_returns=1)
        for records in ray.get(finished):
            yield from records


# -- metrics -------------------------------------------------------------------------------------------------


def episode_record(episode: Episode, rollout, seconds: float) -> dict[str, Any]:
    """One line of ``episodes.jsonl``: the episode's metrics, its path and why it ended."""
    path = metrics.clean_path(rollout.positions[:, :2])
    reference = np.asarray(episode.reference_path, dtype=np.float64)[:, :2]
    goal = np.asarray(episode.goal.position, dtype=np.float64)[:2]
    radius = float(episode.goal.radius)
    succeeded = metrics.success(rollout.stopped, path[-1], goal, radius)
    length = metrics.path_length(path)
    record = {
        "episode_id": int(episode.episode_id),
        "scene_id": episode.scene_id,
        "destination": episode.goal.place,
        "geodesic_distance_m": round(float(episode.geodesic_distance), 3),
        "reference_length_m": round(float(metrics.path_length(reference)), 3),
        "success": bool(succeeded),
        "oracle_success": bool(metrics.oracle_success(path, goal, radius)),
        "ndtw": round(metrics.ndtw(path, reference), 5),
        "sdtw": round(metrics.sdtw(path, reference, succeeded), 5),
        "spl": round(metrics.spl(succeeded, float(episode.geodesic_distance), length), 5),
        "path_length_m": round(length, 3),
        "nav_error_m": round(float(rollout.distance_to_goal), 3)
        if math.isfinite(rollout.distance_to_goal)
        else None,
        "trajectory_error_m": round(metrics.trajectory_error(path, reference), 4),
        "steps": len(rollout.actions),
        "collisions": int(rollout.collisions),
        "end": rollout.end,
        "seconds": round(seconds, 3),
        "path": np.round(path, 3).tolist(),
    }
    if "distance_bin" in episode.info:
        record["distance_bin"] = episode.info["distance_bin"]
    return record


def summarize(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The means of the metrics over ``records``, and per distance bin where there are bins."""
    summary = _means(records)
    scenes = sorted({r["scene_id"] for r in records})
    summary["by_scene"] = {s: _means([r for r in records if r["scene_id"] == s]) for s in scenes}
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

    return {
        "episodes": len(records),
        "steps": int(sum(r["steps"] for r in records)),
        "sr": mean("success"),
        "ndtw": mean("ndtw"),
        "sdtw": mean("sdtw"),
        "spl": mean("spl"),
        "path_length_m": mean("path_length_m"),
        "nav_error_m": mean("nav_error_m"),
        "oracle_sr": mean("oracle_success"),
        "trajectory_error_m": mean("trajectory_error_m"),
        "reference_length_m": mean("reference_length_m"),
        "ended_by_max_steps": int(sum(r["end"] == "max_steps" for r in records)),
    }


def report_markdown(summary: dict[str, Any]) -> str:
    """The report a person reads: the paper's metrics, and Table II's layout when there are distance bins."""
    lines = [
        f"# {summary.get('agent')} on {summary.get('split')}",
        "",
        f"Data: `{summary.get('data')}`; {summary['episodes']} episodes, {summary['steps']} steps, "
        f"{summary.get('seconds')} s ({summary.get('episodes_per_minute')} episodes/min).",
        "",
        "| SR | NDTW | SDTW | SPL | PL (m) | NE (m) | OSR | RMSE (m) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        "| " + " | ".join(_fmt(summary.get(k)) for k in SUMMARY_KEYS) + " |",
    ]
    bins = summary.get("by_distance")
    if bins:
        names = list(bins)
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
    return "\n".join(lines) + "\n"


def _fmt(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def _pictures(out: Path, dataset, records: list[dict[str, Any]], split: str, count: int) -> None:
    """Top-down pictures of ``count`` episodes spread over the run: the agent's path over the reference path."""
    from PIL import Image, ImageDraw

    from signnav.sim.simulator import SimConfig
    from signnav.viz.video import topdown_map

    folder = out / "pictures"
    folder.mkdir(exist_ok=True)
    episodes = {e.episode_id: e for e in dataset.episodes(split)}
    picks = [records[int(i)] for i in np.linspace(0, len(records) - 1, min(count, len(records)))]
    maps: dict[str, Any] = {}
    config = SimConfig()
    for record in picks:
        episode = episodes[record["episode_id"]]
        if episode.scene_id not in maps:
            assets = dataset.assets(episode.scene_id, config)
            maps[episode.scene_id] = topdown_map(assets.scene, assets.grid, 0.05)
        top = maps[episode.scene_id]
        picture = Image.fromarray(top.image)
        draw = ImageDraw.Draw(picture)
        reference = top.to_px(np.asarray(episode.reference_path)[:, :2])
        draw.line([tuple(p) for p in reference], fill=(40, 110, 220), width=3)
        path = top.to_px(np.asarray(record["path"]))
        if len(path) > 1:
            draw.line([tuple(p) for p in path], fill=(220, 40, 40), width=2)
        g = top.to_px(np.asarray(episode.goal.position)[:2])
        r = episode.goal.radius / top.metres_per_px
        draw.ellipse([g[0] - r, g[1] - r, g[0] + r, g[1] + r], outline=(20, 150, 60), width=2)
        s = top.to_px(np.asarray(episode.start_position)[:2])
        draw.ellipse([s[0] - 4, s[1] - 4, s[0] + 4, s[1] + 4], fill=(40, 110, 220))
        points = np.vstack([reference, path, g[None]])
        lo, hi = points.min(axis=0) - 40, points.max(axis=0) + 40
        crop = picture.crop((int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1])))
        caption = f"{record['scene_id']} #{record['episode_id']} {'success' if record['success'] else 'fail'} ndtw {record['ndtw']:.2f}"
        framed = Image.new("RGB", (crop.width, crop.height + 16), (255, 255, 255))
        framed.paste(crop, (0, 16))
        ImageDraw.Draw(framed).text((3, 2), caption, fill=(0, 0, 0))
        import io

        buffer = io.BytesIO()
        framed.save(buffer, format="PNG")
        atomic_write_bytes(folder / f"episode-{record['episode_id']:05d}.png", buffer.getvalue())
