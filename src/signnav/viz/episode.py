"""``signnav render episode``: an agent's run through one episode, as a video a person can look at."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from signnav.agents import make_agent
from signnav.env.signnav_env import SignNavEnv
from signnav.evaluation.rollout import run_episode
from signnav.viz.video import compose_frame, topdown_map, write_video

_ACTION_NAMES = ("STOP", "FORWARD", "LEFT", "RIGHT")


def render_episode_video(
    data: str | os.PathLike[str],
    split: str,
    episode_id: int,
    agent_name: str,
    out: str | os.PathLike[str],
    width: int = 128,
    renderer: str = "fast",
    max_steps: int = 500,
    fps: int = 8,
    seed: int = 0,
) -> dict[str, Any]:
    """Run ``agent_name`` through episode ``episode_id`` and write the video to ``out`` (.mp4 or .gif)."""
    out = Path(out)
    if out.suffix.lower() not in (".mp4", ".gif"):
        from signnav.errors import SignnavError

        raise SignnavError(f"{out}: the video must end in .mp4 or .gif")
    env = SignNavEnv(data, split=split, width=width, renderer=renderer, max_steps=max_steps)
    agent = make_agent(agent_name)
    frames: list[np.ndarray] = []
    state: dict[str, Any] = {"top": None, "path": [], "last": None}

    def on_step(observation: dict[str, Any], info: dict[str, Any]) -> None:
        sim = env.sim
        if state["top"] is None:
            state["top"] = topdown_map(sim.assets.scene, sim.assets.grid)
        position = np.asarray(info["position"][:2])
        if not state["path"] or np.any(state["path"][-1] != position):
            state["path"].append(position)
        rgb, depth, hint = sim.frame()
        caption = (
            f"{info['scene_id']}  episode {info['episode_id']}  to {info['destination']}  step {info['steps']}  "
            f"{info['distance_to_goal']:.1f} m to go  expert: {_ACTION_NAMES[info['oracle_action']]}"
        )
        frames.append(
            compose_frame(
                rgb,
                depth,
                env.config.camera.max_depth,
                hint.box if hint.visible else None,
                hint.crop if hint.visible else None,
                state["top"],
                sim.episode.reference_path,
                np.array(state["path"]),
                sim.pose_array(),
                np.asarray(sim.episode.goal.position),
                caption,
            )
        )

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
