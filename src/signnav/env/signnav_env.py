"""``SignNav-v0``: the Gymnasium environment over a signnav dataset.

    import gymnasium, signnav
    env = gymnasium.make("SignNav-v0", data="runs/lsi", split="val_unseen")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(info["oracle_action"])

Observation (a ``Dict``): ``rgb`` (H, W, 3) uint8, ``depth`` (H, W, 1) float32 metres, ``hint`` (h, w, 3) uint8,
``hint_box`` (5,) float32 (the paper's box feature), ``hint_visible`` 0 or 1. Action: ``Discrete(4)``
(0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT). An episode terminates at STOP and is truncated after
``max_steps`` actions. The reward is the geodesic progress towards the goal in metres, minus 0.01 a step, plus
2.5 for a STOP within the goal radius (as VLN-CE's RL baselines); the paper trains by imitation and ignores it.

``info`` at every step: ``position`` ([x, y, z]), ``heading``, ``goal_position``, ``distance_to_goal``
(geodesic), ``oracle_action``, ``collided``, ``episode_id``, ``scene_id``, ``steps``, ``destination`` (the
place's name, which an agent may use); and at the end ``success``.

In a process that has not imported signnav (a spawned vector-env worker), name it ``"signnav:SignNav-v0"``:
gymnasium imports signnav, which registers it.

``reset(seed=..., options={"episode_id": ID})`` runs episode ID; without it, episodes come in the split's order
(``episode_order="sequential"``) or at random from the environment's seeded generator (``"random"``). A seed
starts the sequence over, so the same seed gives the same episodes and the same observations.
"""

from __future__ import annotations

import os
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from signnav.env.data import Dataset
from signnav.episodes.format import Episode
from signnav.errors import SignnavError
from signnav.sim.camera import CameraConfig
from signnav.sim.hints import HintConfig
from signnav.sim.simulator import SimConfig, Simulator

EPISODE_ORDERS = ("sequential", "random")


def observation_space(config: SimConfig) -> spaces.Dict:
    """The observation space of an environment with this simulator configuration."""
    cam, crop = config.camera, config.hints.crop_size
    return spaces.Dict(
        {
            "rgb": spaces.Box(0, 255, (cam.height, cam.width, 3), np.uint8),
            "depth": spaces.Box(0.0, cam.max_depth, (cam.height, cam.width, 1), np.float32),
            "hint": spaces.Box(0, 255, (crop, crop, 3), np.uint8),
            "hint_box": spaces.Box(0.0, 1.0, (5,), np.float32),
            "hint_visible": spaces.Discrete(2),
        }
    )


def make_sim_config(
    width: int = 128,
    height: int | None = None,
    hfov_deg: float = 90.0,
    max_depth: float = 10.0,
    renderer: str = "fast",
    max_steps: int = 500,
    sim: SimConfig | None = None,
    labels: bool = False,
    **hints: Any,
) -> SimConfig:
    """A SimConfig from the common knobs (``sim`` given whole wins, its ``labels`` set as the dataset's);
    SignnavError naming a bad value."""
    if sim is not None:
        return replace(sim, labels=labels)
    try:
        camera = CameraConfig(width=width, height=height or width, hfov_deg=hfov_deg, max_depth=max_depth)
        return SimConfig(
            camera=camera, hints=HintConfig(**hints), renderer=renderer, max_steps=max_steps, labels=labels
        )
    except (TypeError, ValueError) as error:
        raise SignnavError(str(error)) from None


class SignNavEnv(gym.Env):
    """Signage-driven navigation in one split of a dataset, one episode at a time.

    Args:
        data: a dataset folder made by ``signnav dataset build``.
        split: "train", "val_seen" or "val_unseen".
        episode_order: "sequential" (the split's order, round and round) or "random" (seeded by reset).
        width, height, hfov_deg, max_depth: the camera (default 128 x 128, 90 degrees, 10 m).
        renderer: "fast" or "mesh".
        max_steps: actions before an episode is truncated.
        sim: a whole SimConfig instead of the knobs above (motion and hint noise, agent radius...).
        max_scenes: scenes kept in memory at once.
        render_mode: "rgb_array" to get the camera's RGB from ``render()``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        data: str | os.PathLike[str],
        split: str = "val_unseen",
        episode_order: str = "sequential",
        width: int = 128,
        height: int | None = None,
        hfov_deg: float = 90.0,
        max_depth: float = 10.0,
        renderer: str = "fast",
        max_steps: int = 500,
        sim: SimConfig | None = None,
        max_scenes: int = 4,
        render_mode: str | None = None,
    ) -> None:
        if episode_order not in EPISODE_ORDERS:
            raise SignnavError(f"episode_order must be one of {EPISODE_ORDERS}, got {episode_order!r}")
        if render_mode not in (None, "rgb_array"):
            raise SignnavError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.dataset = Dataset(data, max_scenes=max_scenes)
        self.split = split
        self.episode_list = self.dataset.episodes(split)
        self._index_of = {e.episode_id: i for i, e in enumerate(self.episode_list)}
        self.config = make_sim_config(
            width, height, hfov_deg, max_depth, renderer, max_steps, sim, labels=self.dataset.labels
        )
        self.episode_order = episode_order
        self.render_mode = render_mode
        self.observation_space = observation_space(self.config)
        self.action_space = spaces.Discrete(4)
        self.sim = Simulator(self.config)
        self._next = 0
        self._done = True

    @property
    def episode(self) -> Episode | None:
        return self.sim.episode

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:  # a seed starts the episode sequence over: the same seed, the same episodes
            self._next = 0
        episode = self._choose(options or {})
        assets = self.dataset.assets(episode.scene_id, self.config)
        self.sim.reset(assets, episode, self.np_random)
        self._done = False
        return self._observation(), self.sim.info()

    def step(self, action):
        if self._done:
            raise SignnavError("step() after the episode ended; call reset()")
        if not _is_action(action):
            raise SignnavError(
                f"action must be one of 0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT, got {action!r}"
            )
        outcome = self.sim.step(int(action))
        self._done = outcome.stopped or outcome.truncated
        return self._observation(), float(outcome.reward), outcome.stopped, outcome.truncated, self.sim.info()

    def render(self):
        if self.render_mode == "rgb_array" and self.sim.episode is not None:
            return self.sim.frame()[0].copy()
        return None

    def _choose(self, options: dict[str, Any]) -> Episode:
        unknown = set(options) - {"episode_id", "episode_index"}
        if unknown:
            raise SignnavError(
                f"unknown reset options {sorted(unknown)}; use 'episode_id' or 'episode_index'"
            )
        if "episode_id" in options:
            episode_id = options["episode_id"]
            if not isinstance(episode_id, (int, np.integer)) or int(episode_id) not in self._index_of:
                raise SignnavError(f"split {self.split!r} has no episode with id {episode_id!r}")
            index = self._index_of[int(episode_id)]
        elif "episode_index" in options:
            index = options["episode_index"]
            if not isinstance(index, (int, np.integer)) or not 0 <= index < len(self.episode_list):
                raise SignnavError(f"episode_index must be in [0, {len(self.episode_list)}), got {index!r}")
        elif self.episode_order == "random":
            index = int(self.np_random.integers(len(self.episode_list)))
        else:
            index = self._next
        self._next = (int(index) + 1) % len(self.episode_list)
        return self.episode_list[int(index)]

    def _observation(self) -> dict[str, Any]:
        rgb, depth, hint = self.sim.frame()
        return {
            "rgb": rgb,
            "depth": depth[..., None],
            "hint": hint.crop,
            "hint_box": hint.feature,
            "hint_visible": int(hint.visible),
        }


def _is_action(action: Any) -> bool:
    if isinstance(action, (bool, np.bool_)):
        return False
    try:
        return int(action) in (0, 1, 2, 3) and float(action) == int(action)
    except (TypeError, ValueError):
        return False
