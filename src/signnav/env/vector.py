"""The batched path: many agents in one process, their frames rendered in one call over all cores.

:class:`BatchedSignNavEnv` is a ``gymnasium.vector.VectorEnv`` of ``num_envs`` agents, each running episodes
of the split as :class:`~signnav.env.signnav_env.SignNavEnv` does (same observations, rewards and ``info``),
with the agents' frames rendered together by :meth:`~signnav.sim.render_fast.FastRenderer.render_batch` (one
call per scene the agents are in, spread over numba's threads). Agent ``i`` takes episodes
``i, i + n, i + 2n, ...`` of the split (or random ones), so that a split is covered once by ``len(split) / n``
episodes per agent. Finished agents reset on their next step (gymnasium's "next step" autoreset).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from signnav.env.config import EnvConfig
from signnav.env.data import Dataset
from signnav.env.signnav_env import as_env_config, observation_space
from signnav.errors import SignnavError
from signnav.sim.oracle import GoalFieldCache
from signnav.sim.render_fast import FastRenderer
from signnav.sim.simulator import Simulator


class BatchedSignNavEnv(VectorEnv):
    """``num_envs`` agents over one split, rendered in batches.

    Args:
        config: an :class:`~signnav.env.config.EnvConfig`, or the dataset folder with keywords, as for
            :class:`~signnav.env.signnav_env.SignNavEnv`.
        num_envs: how many agents.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        config: EnvConfig | str | os.PathLike[str] | None = None,
        num_envs: int = 8,
        **kwargs: Any,
    ) -> None:
        if not 1 <= num_envs <= 4096:
            raise SignnavError(f"num_envs must be in [1, 4096], got {num_envs}")
        self.env_config = as_env_config(config, kwargs)
        self.dataset = Dataset(self.env_config.data, max_scenes=self.env_config.max_scenes)
        self.split = self.env_config.split
        self.episode_list = self.dataset.episodes(self.split)
        self.config = self.env_config.sim
        self.num_envs = num_envs
        self.episode_order = self.env_config.episode_order
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = spaces.Discrete(4)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        fields = GoalFieldCache()
        self.sims = [Simulator(self.config, fields) for _ in range(num_envs)]
        self._cursor = list(range(num_envs))
        self._needs_reset = np.zeros(num_envs, dtype=bool)
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self._cursor = list(range(self.num_envs))
        if options:
            raise SignnavError("BatchedSignNavEnv.reset takes no options")
        for i in range(self.num_envs):
            self._start(i)
        self._needs_reset[:] = False
        return self._observations(), self._infos([sim.info() for sim in self.sims])

    def step(self, actions):
        actions = np.asarray(actions).reshape(-1)
        if actions.shape != (self.num_envs,):
            raise SignnavError(f"step() needs {self.num_envs} actions, got shape {np.shape(actions)}")
        if not np.issubdtype(actions.dtype, np.integer) or not np.all(np.isin(actions, (0, 1, 2, 3))):
            raise SignnavError(
                f"actions must be 0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT or 3 TURN_RIGHT, got {actions.tolist()}"
            )
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos = []
        for i, sim in enumerate(self.sims):
            if self._needs_reset[i]:
                self._start(i)
                self._needs_reset[i] = False
                infos.append(sim.info())
                continue
            outcome = sim.step(int(actions[i]))
            self._needs_reset[i] = outcome.stopped or outcome.truncated
            terminated[i], truncated[i], rewards[i] = outcome.stopped, outcome.truncated, outcome.reward
            infos.append(sim.info())
        return self._observations(), rewards, terminated, truncated, self._infos(infos)

    def _start(self, i: int) -> None:
        if self.episode_order == "random":
            index = int(self._rng.integers(len(self.episode_list)))
        else:
            index = self._cursor[i] % len(self.episode_list)
            self._cursor[i] += self.num_envs
        episode = self.episode_list[index]
        sim = self.sims[i]
        sim.reset(
            self.dataset.assets(episode.scene_id, self.config),
            episode,
            np.random.default_rng(self._rng.integers(2**63)),
        )

    def _observations(self) -> dict[str, np.ndarray]:
        """Everyone's observation, the frames of agents in the same scene rendered in one batched call."""
        cam, crop = self.config.camera, self.config.hints.crop_size
        n = self.num_envs
        rgb = np.empty((n, cam.height, cam.width, 3), dtype=np.uint8)
        depth = np.empty((n, cam.height, cam.width, 1), dtype=np.float32)
        hint = np.empty((n, crop, crop, 3), dtype=np.uint8)
        hint_box = np.empty((n, 5), dtype=np.float32)
        visible = np.empty(n, dtype=np.int64)
        groups: dict[int, list[int]] = {}
        for i, sim in enumerate(self.sims):
            groups.setdefault(id(sim.assets), []).append(i)
        for members in groups.values():
            assets = self.sims[members[0]].assets
            if isinstance(assets.renderer, FastRenderer):
                poses = np.array(
                    [[s.pose.x, s.pose.y, s.pose.heading] for s in (self.sims[i] for i in members)]
                )
                frames, depths = assets.renderer.render_batch(poses)
                for k, i in enumerate(members):
                    self.sims[i].set_frame(frames[k], depths[k])
            for i in members:
                frame, d, h = self.sims[i].frame()
                rgb[i], depth[i, ..., 0], hint[i], hint_box[i], visible[i] = (
                    frame,
                    d,
                    h.crop,
                    h.feature,
                    int(h.visible),
                )
        return {"rgb": rgb, "depth": depth, "hint": hint, "hint_box": hint_box, "hint_visible": visible}

    def _infos(self, infos: list[dict[str, Any]]) -> dict[str, Any]:
        """Gymnasium's vector info: a dict of arrays, with ``_key`` masks where only some agents have a
        key."""
        out: dict[str, Any] = {}
        keys = {k for info in infos for k in info}
        for key in sorted(keys):
            present = np.array([key in info for info in infos])
            values = [info.get(key) for info in infos]
            if key in ("position", "goal_position"):
                out[key] = np.array([v if v is not None else np.zeros(3) for v in values], dtype=np.float64)
            elif isinstance(next(v for v in values if v is not None), str):
                out[key] = np.array([v if v is not None else "" for v in values], dtype=object)
            elif key == "success":
                out[key] = np.array([bool(v) for v in values])
            else:
                out[key] = np.array([v if v is not None else 0 for v in values])
            out[f"_{key}"] = present
        return out
