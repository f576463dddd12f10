"""``signnav render episode``: an agent's run through one episode, as a video a person can look at.

The run is evaluation's (an env, an agent, :func:`~signnav.runs.rollout.run_episode`); the drawing is
:mod:`signnav.viz`'s, fed the frames and the path."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from signnav.agents import make_agent
from signnav.env.config import EnvConfig, sim_config
from signnav.env.signnav_env import SignNavEnv
from signnav.errors import SignnavError
from signnav.runs.parallel import one_thread_here
from signnav.runs.rollout import run_episode
from signnav.viz.maps import topdown_map
from signnav.viz.video import VIDEO_SUFFIXES, compose_frame, write_video

_ACTION_NAMES = ("STOP", "FORWARD", "LEFT", "RIGHT")


def render_episode_video(
    data: str | os.PathLike[str],
    split: str,
    episode_id: int,
    agent_name: str,
    out: str | os.PathLike[str],
    width: int = 128,
    renderer: str = "fast",
    max_steps: int | None = None,
    fps: int = 8,
    seed: int = 0,
    noise: str = "clean",
    crop_from: str = "sensor",
    arrival_hint: bool = True,
) -> dict[str, Any]:
    """Run ``agent_name`` through episode ``episode_id`` and write the video to ``out`` (.mp4 or .gif), under
    the noise profile ``noise``, with the hint crop cut from ``crop_from`` and the arrival mark as a hint or
    not (see :class:`signnav.evaluation.config.EvalConfig`)."""
    out = Path(out)
    if out.suffix.lower() not in VIDEO_SUFFIXES:
        raise SignnavError(f"{out}: the video must end in .mp4 or .gif")
    if out.is_dir():
        raise SignnavError(f"{out} is a folder; give the video's file name")
    sim = sim_config(
        width=width,
        renderer=renderer,
        max_steps=max_steps,
        noise=noise,
        crop_from=crop_from,
        arrival_hint=arrival_hint,
    )
    config = EnvConfig(str(data), split, sim=sim)  # type: ignore[arg-type]
    env = SignNavEnv(config)
    agent = make_agent(agent_name)
    frames: list[np.ndarray] = []
    state: dict[str, Any] = {"top": None, "path": []}

    def on_step(observation: dict[str, Any], info: dict[str, Any]) -> None:
        sim = env.sim
        if state["top"] is None:
            state["top"] = topdown_map(sim.assets.scene, sim.assets.grid)
        position = np.asarray(info["position"][:2])
        if not state["path"] or np.any(state["path"][-1] != position):
            state["path"].append(position)
        caption = (
            f"{info['scene_id']}  episode {info['episode_id']}  to {info['destination']}  "
            f"step {info['steps']}  {info['distance_to_goal']:.1f} m to go  "
            f"expert: {_ACTION_NAMES[info['oracle_action']]}"
        )
        visible = bool(observation["hint_visible"])
        frames.append(
            compose_frame(
                observation["rgb"],
                observation["depth"][..., 0],
                env.config.camera.max_depth,
                sim.frame()[2].box if visible else None,
                observation["hint"] if visible else None,
                state["top"],
                sim.episode.reference_path,
                np.array(state["path"]),
                sim.pose_array(),
                np.asarray(sim.episode.goal.position),
                caption,
            )
        )

    with one_thread_here():  # rendering and a learned agent in one process: one thread each
        rollout = run_episode(env, agent, episode_id, on_step=on_step, seed=seed)
    write_video(frames, out, fps=fps)
    return {
        "out": str(out),
        "frames": len(frames),
        "episode_id": rollout.episode_id,
        "scene_id": rollout.scene_id,
        "agent": agent_name,
        "success": rollout.success,
        "end": rollout.end,
        "steps": len(rollout.actions),
        "distance_to_goal_m": round(rollout.distance_to_goal, 3),
    }
