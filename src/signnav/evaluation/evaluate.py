"""``signnav eval``: run an agent over a split and measure it as the paper does.

Writes into the run folder (:mod:`.runfolder`): ``episodes.jsonl`` (one record per episode, appended as
episodes finish, so an interrupted run resumes without redoing or losing any), ``summary.json`` (the means,
per scene and per reference-length bin), ``report.md``, ``config.json`` and ``pictures/``.

Episodes run over ``workers`` local processes or a Ray cluster (:mod:`signnav.runs.parallel`). Each
episode's result depends only on the episode, the agent and the seed, so results do not depend on the worker
count; ``episodes.jsonl`` is rewritten in episode order when the run completes. A learned agent's results
also depend a little on the CPU (:mod:`signnav.machine`): ``summary.json`` names the machines that drove
the run (with Ray, its workers may be others).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

from signnav.episodes.format import spread_evenly
from signnav.errors import SignnavError
from signnav.evaluation.config import EvalConfig
from signnav.evaluation.records import episode_record, summarize
from signnav.evaluation.report import report_markdown, write_pictures
from signnav.evaluation.runfolder import RunFolder
from signnav.fileio import atomic_write_bytes, write_json
from signnav.machine import describe
from signnav.runs.parallel import map_chunks, scene_chunks

DEFAULT_WIDTH = 128


def evaluate(config: EvalConfig) -> dict[str, Any]:
    """Run the evaluation (see the module) and return the summary."""
    from signnav.env.data import Dataset

    agent = make_evaluated_agent(config)  # a bad checkpoint fails here, before any work
    if config.width is None:
        config = replace(config, width=int(getattr(agent, "image_width", DEFAULT_WIDTH)))
    if config.checkpoint is None and getattr(agent, "checkpoint", None) is not None:
        config = replace(config, checkpoint=str(agent.checkpoint))  # the agent's default weights, named
    dataset = Dataset(config.data)
    episodes = dataset.episodes(config.split)
    if config.episodes is not None:
        try:
            episodes = spread_evenly(episodes, config.episodes, config.offset)
        except ValueError as error:
            raise SignnavError(f"{config.split}: {error}") from None
    folder = RunFolder(config)
    done = folder.prepare(e.episode_id for e in episodes)
    todo = [e for e in episodes if e.episode_id not in done]
    here = describe()  # the machine that drives the run (Ray's workers may be others)
    if todo and here not in folder.machines:  # named before the episodes run, so that a stop keeps it
        folder.machines.append(here)
        folder.save_run(float(folder.read_run().get("seconds", 0.0)))
    start = time.perf_counter()
    jobs = [(config, ids) for ids in scene_chunks(todo)]
    with open(folder.log, "a", encoding="utf-8") as log:
        records = map_chunks(run_chunk, jobs, workers=config.workers, ray=config.ray)
        for record in _progress(records, len(episodes), len(done), config.progress):
            log.write(json.dumps(record, separators=(",", ":")) + "\n")
            log.flush()
            done[record["episode_id"]] = record
    run_seconds = time.perf_counter() - start
    seconds = run_seconds + float(folder.read_run().get("seconds", 0.0))
    records = [done[e.episode_id] for e in episodes]
    folder.write_records(records)
    summary = summarize(records, dataset.scene_kinds())
    summary.update(
        agent=config.agent,
        split=config.split,
        offset=config.offset,
        data=config.data,
        checkpoint=config.checkpoint,
        seed=config.seed,
        noise=config.noise,
        crop_from=config.crop_from,
        arrival_hint=config.arrival_hint,
        seconds=round(seconds, 2),
        episodes_per_minute=round(60.0 * len(todo) / max(run_seconds, 1e-9), 2) if todo else None,
        workers=config.workers if config.ray is None else f"ray:{config.ray}",
        step_limit=_step_limit_rule(config),
        machines=folder.machines,
    )
    write_json(folder.path / "summary.json", summary)
    folder.save_run(seconds)
    atomic_write_bytes(folder.path / "report.md", report_markdown(summary).encode())
    if config.pictures:
        write_pictures(folder.path, dataset, records, config.split, config.pictures)
    return summary


def _step_limit_rule(config: EvalConfig) -> str:
    if config.max_steps is not None:
        return f"{config.max_steps} actions for every episode"
    return "500 actions, or 3 times the oracle's action count where that is more"


def make_evaluated_agent(config: EvalConfig) -> Any:
    """The agent of ``config``, made as every worker makes it."""
    from signnav.agents import make_agent

    kwargs: dict[str, Any] = dict(config.agent_options)
    if config.checkpoint is not None:
        if not Path(config.checkpoint).is_file():
            raise SignnavError(f"{config.checkpoint}: no such checkpoint file")
        kwargs["checkpoint"] = config.checkpoint
    return make_agent(config.agent, **kwargs)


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


_WORKER: dict[str, Any] = {}

# What an evaluation's environment is made of (evaluation_env): its data and split, and the fields of its
# config that are sim_config's keywords of the same name; a worker keeps its environment while they stay
# the same.
SIM_FIELDS = ("max_steps", "width", "renderer", "noise", "crop_from", "arrival_hint")
ENV_FIELDS = ("data", "split", *SIM_FIELDS)


def evaluation_env(config: EvalConfig) -> Any:
    """The environment an evaluation runs its episodes in: its data and split, its image side and sensor
    settings, its step limit (a replay of an evaluation folder makes it from the folder's config)."""
    from signnav.env.config import EnvConfig, sim_config
    from signnav.env.signnav_env import SignNavEnv

    sim = sim_config(**{name: getattr(config, name) for name in SIM_FIELDS})
    return SignNavEnv(EnvConfig(config.data, config.split, max_scenes=2, sim=sim))


def run_chunk(job: tuple[EvalConfig, list[int]]) -> list[dict[str, Any]]:
    """Run episodes ``ids`` (one worker's share) and return their records."""
    from signnav.runs.rollout import run_episode

    config, ids = job
    key = tuple(getattr(config, name) for name in ENV_FIELDS)
    if _WORKER.get("key") != key:
        _WORKER["env"] = evaluation_env(config)
        _WORKER["key"] = key
    env = _WORKER["env"]
    agent = make_evaluated_agent(config)
    records = []
    for episode_id in ids:
        started = time.perf_counter()
        rollout = run_episode(env, agent, episode_id, seed=config.seed)
        episode = env.episode_list[env.index_of(episode_id)]
        records.append(episode_record(episode, rollout, time.perf_counter() - started))
    return records
