"""``signnav viz attention``: run a START checkpoint through an episode and draw where its hint token looks
(the paper's attention figure) on the steps where a hint is visible."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from signnav.errors import SignnavError


def render_attention(
    checkpoint: str | os.PathLike[str] | None,
    data: str | os.PathLike[str],
    split: str,
    episode_id: int,
    out: str | os.PathLike[str],
    frames: int = 6,
    seed: int = 0,
    follow: str = "policy",
) -> dict[str, Any]:
    """Run through episode ``episode_id`` with the START agent of ``checkpoint`` (``follow="policy"``) or
    along the expert's route (``"oracle"``); write ``frames`` panels (spread over the steps with a visible
    hint) of the model's hint attention over the RGB to ``out`` (PNG)."""
    import torch

    from signnav.agents.oracle import OracleAgent
    from signnav.agents.start import StartAgent
    from signnav.env.config import EnvConfig, sim_config
    from signnav.env.signnav_env import SignNavEnv
    from signnav.fileio import atomic_write_bytes
    from signnav.models import batch_from_observations
    from signnav.runs.parallel import one_thread_here
    from signnav.runs.rollout import run_episode
    from signnav.viz.attention import attention_overlay, attention_sheet

    out = Path(out)
    if out.suffix.lower() != ".png" or out.is_dir():
        raise SignnavError(f"{out}: the figure is a .png file")
    if frames < 1:
        raise SignnavError(f"frames must be at least 1, got {frames}")
    if follow not in ("policy", "oracle"):
        raise SignnavError(f"follow must be 'policy' or 'oracle', got {follow!r}")
    agent = StartAgent(checkpoint)
    config = agent.model.config
    if not config.use_spatial:
        raise SignnavError("this checkpoint has no spatial-aware transformer, so no hint attention to draw")
    sim = sim_config(width=config.image_width, height=config.image_height, crop_size=config.hint_size)
    env = SignNavEnv(EnvConfig(str(data), split, sim=sim))  # type: ignore[arg-type]
    seen: list[dict[str, Any]] = []
    driver = agent if follow == "policy" else OracleAgent()
    with one_thread_here():  # rendering and the model in one process: one thread each
        rollout = run_episode(env, driver, episode_id, on_step=lambda o, i: seen.append(dict(o)), seed=seed)
    steps = [t for t, o in enumerate(seen) if o["hint_visible"]]
    if not steps:
        raise SignnavError(f"episode {episode_id}: no hint was visible on the way; choose another episode")
    picks = [steps[int(i)] for i in np.linspace(0, len(steps) - 1, min(frames, len(steps))).round()]
    previous = [4, *rollout.actions]
    rows, cols = config.patch_grid
    panels, captions = [], []
    with torch.inference_mode():
        for t in picks:
            inputs = batch_from_observations(seen[t], previous[t])
            weights = agent.model.hint_attention(inputs, average_heads=True)[0, 0].reshape(rows, cols)
            box = seen[t]["hint_box"][:4] * np.array([config.image_width, config.image_height] * 2)
            panels.append(attention_overlay(seen[t]["rgb"], weights.float().numpy(), box))
            captions.append(f"step {t}")
    atomic_write_bytes(out, attention_sheet(panels, captions))
    return {
        "out": str(out),
        "episode_id": int(episode_id),
        "steps_with_hint": len(steps),
        "panels": len(panels),
    }
