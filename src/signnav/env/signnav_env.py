"""``SignNav-v0``: the Gymnasium environment over a signnav dataset.

    import gymnasium, signnav
    env = gymnasium.make("SignNav-v0", data="runs/lsi", split="val_unseen")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(info["oracle_action"])

Observation (a ``Dict``): ``rgb`` (H, W, 3) uint8, ``depth`` (H, W, 1) float32 metres, ``hint`` (h, w, 3)
uint8, ``hint_box`` (5,) float32 (the paper's box feature), ``hint_visible`` 0 or 1. Action: ``Discrete(4)``
(0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT). An episode terminates at STOP and is truncated at its
step limit: VLN-CE's 500 actions, raised to three times the oracle's action count for an episode whose oracle
needs more (:func:`signnav.sim.simulator.episode_step_limit`; ``info["max_steps"]``). The reward is the
geodesic progress towards the goal in metres, minus 0.01 a step, plus 2.5 for a STOP within the goal radius
(as VLN-CE's RL baselines); the paper trains by imitation and ignores it.

``info`` at every step: ``position`` ([x, y, z]), ``heading``, ``goal_position``, ``distance_to_goal``
(geodesic), ``oracle_action``, ``collided``, ``episode_id``, ``scene_id``, ``steps``, ``max_steps``,
``destination`` (the place's name, which an agent may use); and at the end ``success``. ``info`` is the
simulator's knowledge: only the oracle (a privileged agent) may act on it.

In a process that has not imported signnav (a spawned vector-env worker), name it ``"signnav:SignNav-v0"``:
gymnasium imports signnav, which registers it.

``reset(seed=..., options={"episode_id": ID})`` runs episode ID; without it, episodes come in the split's
order (``episode_order="sequential"``) or at random from the environment's seeded generator (``"random"``). A
seed starts the sequence over, so the same seed gives the same episodes and the same observations.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from signnav.env.config import EnvConfig
from signnav.env.data import Dataset
from signnav.episodes.format import Episode
from signnav.errors import SignnavError
from signnav.observation import ObservationSpec
from signnav.sim.simulator import SimConfig, Simulator


def observation_space(config: SimConfig) -> spaces.Dict:
    """The observation space of an environment with this simulator configuration (see
    :mod:`signnav.observation` for the keys)."""
    spec = observation_spec(config)
    return spaces.Dict(
        {
            "rgb": spaces.Box(0, 255, spec.shapes["rgb"], np.uint8),
            "depth": spaces.Box(0.0, spec.max_depth, spec.shapes["depth"], np.float32),
            "hint": spaces.Box(0, 255, spec.shapes["hint"], np.uint8),
            "hint_box": spaces.Box(0.0, 1.0, spec.shapes["hint_box"], np.float32),
            "hint_visible": spaces.Discrete(2),
        }
    )


def observation_spec(config: SimConfig) -> ObservationSpec:
    """The shapes of this simulator configuration's observations."""
    cam = config.camera
    return ObservationSpec(cam.height, cam.width, config.hints.crop_size, cam.max_depth)


def as_env_config(config: EnvConfig | str | os.PathLike[str] | None, kwargs: dict[str, Any]) -> EnvConfig:
    """An EnvConfig given whole, or built from a dataset folder and ``gymnasium.make``-style keywords."""
    if isinstance(config, EnvConfig):
        if kwargs:
            raise SignnavError(
                f"give either an EnvConfig or keywords ({', '.join(sorted(kwargs))}), not both"
            )
        return config
    if config is not None:
        kwargs = {"data": config, **kwargs}
    if "data" not in kwargs:
        raise SignnavError("an environment needs a dataset folder: SignNavEnv(data=...) or an EnvConfig")
    return EnvConfig.from_kwargs(**kwargs)


class SignNavEnv(gym.Env):
    """Signage-driven navigation in one split of a dataset, one episode at a time.

    Args:
        config: an :class:`~signnav.env.config.EnvConfig`, or the dataset folder; keywords build the config
            as :meth:`EnvConfig.from_kwargs` does (``split``, ``episode_order``, ``max_scenes``, ``sim``, or
            the simulator's knobs ``width``, ``height``, ``hfov_deg``, ``max_depth``, ``renderer``,
            ``max_steps``, ``noise`` (a profile's name: "clean", "realistic", "harsh";
            :mod:`signnav.sim.noise`) and any ``HintConfig`` field, e.g. ``crop_from``, ``sensor_width_px``,
            ``arrival_hint``).
        render_mode: "rgb_array" to get the camera's RGB from ``render()``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        config: EnvConfig | str | os.PathLike[str] | None = None,
        *,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise SignnavError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.env_config = as_env_config(config, kwargs)
        self.dataset = Dataset(self.env_config.data, max_scenes=self.env_config.max_scenes)
        self.split = self.env_config.split
        self.episode_list = self.dataset.episodes(self.split)
        self._index_of = {e.episode_id: i for i, e in enumerate(self.episode_list)}
        self.config = self.env_config.sim
        self.episode_order = self.env_config.episode_order
        self.render_mode = render_mode
        self.observation_space = observation_space(self.config)
        self.action_space = spaces.Discrete(4)
        self.sim = Simulator(self.config)
        self._next = 0
        self._done = True

    @property
    def episode(self) -> Episode | None:
        return self.sim.episode

    def index_of(self, episode_id: int) -> int:
        """The position of episode ``episode_id`` in the split; SignnavError if the split has none."""
        if isinstance(episode_id, (bool, np.bool_)) or not isinstance(episode_id, (int, np.integer)):
            raise SignnavError(f"an episode id is an integer, got {episode_id!r}")
        if int(episode_id) not in self._index_of:
            raise SignnavError(f"split {self.split!r} has no episode with id {episode_id!r}")
        return self._index_of[int(episode_id)]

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
            index = self.index_of(options["episode_id"])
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
    """An element of ``Discrete(4)``: an integer (Python, numpy, or a 0-d integer array) in 0..3, not a bool
    or a string."""
    if isinstance(action, np.ndarray) and action.shape == ():
        action = action[()]
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        return False
    return 0 <= int(action) <= 3
