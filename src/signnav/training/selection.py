"""Choosing the model: a policy's scores on val_seen episodes spread over the split, while it trains.

The episodes run in ``workers`` processes through the parallel episode map (each chunk one scene, each
worker one thread of torch and of numba), the policy loaded in each from a checkpoint file of the weights
being scored; ``workers=1`` runs them here, one thread each as well, so the scores are the same whatever the
workers. An episode is run as ``signnav eval --agent start --agent-set look_for_sign=false --agent-set
unstick=false --agent-set explore=false --agent-set look_again=null --agent-set hand_over=null`` runs it
(the bare greedy policy, without the agent's behaviours around the model; with ``unstick``, as
``unstick=true`` does; the same episode seed), so the SR and SPL are those of that ``signnav eval`` on the
same episodes when it renders as the run does (the model's image and crop sizes; the step limit is set by
the run's expert). With ``agent`` (a run's ``deployed_agent``) the episodes are the START agent's with its
behaviours at their defaults, as plain ``signnav eval --agent start`` runs them (on 200 lsi val_seen
episodes the shipped file scored 0.845 both ways).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from signnav import metrics
from signnav.episodes.format import spread_evenly
from signnav.runs.parallel import map_chunks, scene_chunks


@dataclass(frozen=True)
class ScoreJob:
    """A chunk of episodes (one scene) to run with the policy of ``checkpoint`` (picklable)."""

    data: str
    split: str
    sim: Any  # SimConfig
    checkpoint: str
    seed: int
    episode_ids: tuple[int, ...]
    unstick: bool = False
    agent: Callable[[str], Any] | None = None


def score_policy(
    model,
    data: str,
    split: str,
    episodes: int,
    sim,
    seed: int = 0,
    workers: int = 1,
    scratch: str | os.PathLike[str] | None = None,
    unstick: bool = False,
    agent: Callable[[str], Any] | None = None,
) -> dict[str, Any]:
    """SR, SPL and the mean distance left of ``model`` run greedily on ``episodes`` episodes of ``split``
    (spread over it), in ``workers`` processes. The weights are written to a temporary checkpoint in
    ``scratch`` (a folder; the system's temporary folder by default) for the workers to load. ``unstick``:
    with the wall reflex (:class:`~signnav.models.policy.WallReflex`). ``agent``: run the agent it makes from
    the checkpoint's path instead (picklable, e.g. :class:`signnav.agents.start.StartAgent`: its behaviours
    around the model at their defaults, as ``signnav eval --agent start`` runs it; ``unstick`` is then the
    agent's)."""
    from signnav.env.data import Dataset
    from signnav.models import save_checkpoint

    if episodes == 0:
        return {"sr": 0.0, "spl": 0.0, "distance_left_m": float("nan"), "episodes": 0}
    listed = Dataset(data).episodes(split)
    chosen = spread_evenly(listed, episodes)
    with tempfile.TemporaryDirectory(dir=scratch, prefix="scoring-") as folder:
        path = str(Path(folder) / "policy.safetensors")
        save_checkpoint(path, model)
        jobs = [
            ScoreJob(str(data), split, sim, path, int(seed), tuple(ids), bool(unstick), agent)
            for ids in scene_chunks(chosen)
        ]
        rows = {row[0]: row[1:] for row in map_chunks(score_chunk, jobs, workers=workers)}
    model.train()
    successes, spls, left = (np.array([rows[e.episode_id][k] for e in chosen], float) for k in range(3))
    return {
        "sr": round(float(np.mean(successes)), 4),
        "spl": round(float(np.mean(spls)), 4),
        "distance_left_m": round(float(np.nanmean(left)), 3) if not np.all(np.isnan(left)) else float("nan"),
        "episodes": len(chosen),
    }


def score_chunk(job: ScoreJob) -> list[tuple[int, float, float, float]]:
    """(episode id, success, SPL, distance left) of each episode of ``job`` (run in a worker)."""
    from signnav.env.config import EnvConfig
    from signnav.env.signnav_env import SignNavEnv
    from signnav.models import load_checkpoint
    from signnav.models.policy import StartPolicy
    from signnav.runs.rollout import run_episode

    env = SignNavEnv(EnvConfig(job.data, job.split, max_scenes=1, sim=job.sim))  # type: ignore[arg-type]
    by_id = {e.episode_id: e for e in env.episode_list}
    if job.agent is not None:
        policy = job.agent(job.checkpoint)
    else:
        policy = StartPolicy(load_checkpoint(job.checkpoint)[0], unstick=job.unstick)
    rows = []
    for episode_id in job.episode_ids:
        rollout = run_episode(env, policy, episode_id, seed=job.seed)
        walked = metrics.path_length(metrics.clean_path(rollout.positions[:, :2]))
        spl = metrics.spl(bool(rollout.success), float(by_id[episode_id].geodesic_distance), walked)
        left = rollout.distance_to_goal if np.isfinite(rollout.distance_to_goal) else np.nan
        rows.append((episode_id, float(rollout.success), spl, left))
    env.close()
    return rows
