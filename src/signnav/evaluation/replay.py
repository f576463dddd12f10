"""Replaying a START evaluation folder's episodes as they ran, to look inside the agent at every step.

    records, config, agent = start_folder_beside_rule(folder, workers)
    rows = replay_episodes(my_replay, config, sorted(records), workers)

``my_replay((config, ids))`` makes the folder's agent
(:func:`~signnav.evaluation.evaluate.make_evaluated_agent`) and environment
(:func:`~signnav.evaluation.evaluate.evaluation_env`), runs the episodes ``ids`` and returns one row each; it
must be a module-level function (worker processes call it). ``benchmarks/stops_beside_rule.py`` and
``benchmarks/start_timelines.py`` are built this way.
"""

from __future__ import annotations

from collections.abc import Callable
from multiprocessing import Pool
from pathlib import Path
from typing import Any

from signnav.errors import SignnavError
from signnav.evaluation.config import EvalConfig
from signnav.evaluation.evaluate import make_evaluated_agent
from signnav.evaluation.runfolder import read_config, read_records

Job = tuple[EvalConfig, list[int]]


def start_folder_beside_rule(
    folder: str | Path, workers: int
) -> tuple[dict[int, dict[str, Any]], EvalConfig, Any]:
    """The records (by episode id), config and agent (as it ran) of a START eval folder whose agent runs the
    rule agent beside its model (``explore``, ``look_again`` or ``hand_over``).

    Raises:
        SignnavError: no records, not a START folder, no rule agent beside the model, or ``workers`` < 1.
    """
    records = {int(r["episode_id"]): r for r in read_records(folder)}
    if not records:
        raise SignnavError(f"{folder}: no episodes recorded")
    config = read_config(folder)
    if config.agent != "start":
        raise SignnavError(f"{folder}: not a START signnav eval folder")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SignnavError(f"--workers must be at least 1, got {workers}")
    agent = make_evaluated_agent(config)
    if agent._explorer is None:  # noqa: SLF001
        raise SignnavError(f"{folder}: its START agent runs no rule agent beside its model")
    return records, config, agent


def replay_episodes(
    replay: Callable[[Job], list[dict[str, Any]]], config: EvalConfig, ids: list[int], workers: int
) -> list[dict[str, Any]]:
    """``replay`` over ``ids`` in ``workers`` processes, each given a run of neighbouring ids (one building
    after another, as ``signnav eval`` runs them, so that each loads few scenes); the rows in ``ids``'
    order."""
    share = -(-len(ids) // workers)
    jobs = [(config, ids[i : i + share]) for i in range(0, len(ids), share)]
    if workers == 1 or len(jobs) == 1:
        return [row for job in jobs for row in replay(job)]
    with Pool(workers) as pool:
        return [row for part in pool.map(replay, jobs) for row in part]
