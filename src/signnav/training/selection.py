"""Choosing the model: a policy's scores on val_seen episodes spread over the split, while it trains."""

from __future__ import annotations

from typing import Any

import numpy as np


def score_policy(model, data: str, split: str, episodes: int, sim, seed: int = 0) -> dict[str, Any]:
    """SR, SPL and the mean distance left of ``model`` run greedily on ``episodes`` episodes of ``split``."""
    from signnav.env.config import EnvConfig
    from signnav.env.signnav_env import SignNavEnv
    from signnav.models.policy import StartPolicy
    from signnav.runs.rollout import run_episode

    if episodes == 0:
        return {"sr": 0.0, "spl": 0.0, "distance_left_m": float("nan"), "episodes": 0}
    env = SignNavEnv(EnvConfig(data, split, max_scenes=4, sim=sim))  # type: ignore[arg-type]
    chosen = [
        env.episode_list[(i * len(env.episode_list)) // episodes]
        for i in range(min(episodes, len(env.episode_list)))
    ]
    policy = StartPolicy(model)
    successes, spls, left = [], [], []
    for episode in chosen:
        rollout = run_episode(env, policy, episode.episode_id, seed=seed)
        walked = float(np.linalg.norm(np.diff(rollout.positions[:, :2], axis=0), axis=1).sum())
        geodesic = float(episode.geodesic_distance)
        successes.append(rollout.success)
        spls.append(rollout.success * geodesic / max(geodesic, walked))
        left.append(rollout.distance_to_goal if np.isfinite(rollout.distance_to_goal) else np.nan)
    model.train()
    return {
        "sr": round(float(np.mean(successes)), 4),
        "spl": round(float(np.mean(spls)), 4),
        "distance_left_m": round(float(np.nanmean(left)), 3) if not np.all(np.isnan(left)) else float("nan"),
        "episodes": len(chosen),
    }
