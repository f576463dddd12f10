"""The robot in the building: one agent in one scene, stepping through an episode.

:class:`SceneAssets` is what a scene needs at run time (its semantics, navigable grid, renderer and hint
finder), built once per scene and shared by every episode in it. :class:`Simulator` runs one episode at a
time: it applies actions (:mod:`signnav.sim.agent`), renders what the agent sees, finds the hint, and knows
the geodesic distance to the goal and the oracle's action at every pose.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from signnav.episodes.format import Episode
from signnav.errors import SignnavError
from signnav.geometry import Action, Pose2
from signnav.navigation.grid import NavGrid, build_nav_grid
from signnav.scenes.io import load_scene
from signnav.scenes.semantics import Scene
from signnav.signage.world import WorldConfig, signs_have_labels
from signnav.sim.agent import MotionConfig, step
from signnav.sim.camera import CameraConfig
from signnav.sim.hints import Hint, HintConfig, HintFinder
from signnav.sim.oracle import GoalFieldCache, Oracle, OracleConfig
from signnav.sim.render_fast import FastRenderer
from signnav.sim.render_mesh import MeshRenderer

RENDERERS: tuple[str, ...] = ("fast", "mesh")
SLACK_REWARD = -0.01
SUCCESS_REWARD = 2.5


@dataclass(frozen=True)
class SimConfig:
    """Everything about the simulated robot.

    Attributes:
        camera: the RGB-D camera.
        motion: actions and actuation noise.
        hints: when a sign is read, hint noise.
        oracle: the expert.
        renderer: "fast" (2.5-D column renderer) or "mesh" (Embree over the scene's triangles).
        max_steps: an episode is cut (truncated) after this many actions.
        agent_radius: the agent's radius (m); None takes the radius the dataset was made for.
        depth_noise: standard deviation of multiplicative Gaussian noise on depth (0: none).
        step_limit_factor: an episode whose oracle needs more than ``max_steps / step_limit_factor`` actions
            gets ``step_limit_factor`` times the oracle's count instead (see :func:`episode_step_limit`);
            0 keeps ``max_steps`` for every episode.
    """

    camera: CameraConfig = field(default_factory=CameraConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    hints: HintConfig = field(default_factory=HintConfig)
    oracle: OracleConfig = field(default_factory=OracleConfig)
    renderer: str = "fast"
    max_steps: int = 500
    agent_radius: float | None = None
    depth_noise: float = 0.0
    step_limit_factor: float = 3.0

    def __post_init__(self) -> None:
        if self.renderer not in RENDERERS:
            raise ValueError(f"SimConfig.renderer must be one of {RENDERERS}, got {self.renderer!r}")
        if not 1 <= self.max_steps <= 1_000_000:
            raise ValueError(f"SimConfig.max_steps must be in [1, 1000000], got {self.max_steps}")
        if self.agent_radius is not None and not 0.0 < self.agent_radius <= 1.0:
            raise ValueError(f"SimConfig.agent_radius must be in (0, 1] m, got {self.agent_radius}")
        if self.depth_noise < 0:
            raise ValueError(f"SimConfig.depth_noise must be >= 0, got {self.depth_noise}")
        if not 0.0 <= self.step_limit_factor <= 100.0:
            raise ValueError(f"SimConfig.step_limit_factor must be in [0, 100], got {self.step_limit_factor}")


class SceneAssets:
    """A scene ready to simulate: semantics, navigable grid, renderer and hint finder."""

    def __init__(self, scene: Scene, config: SimConfig) -> None:
        self.scene = scene
        nav = WorldConfig.from_dict(scene.metadata.get("world_config", {})).nav
        radius = config.agent_radius if config.agent_radius is not None else scene.agent_radius
        self.grid: NavGrid = build_nav_grid(scene.plan, replace(nav, agent_radius=radius))
        labels = signs_have_labels(scene)
        if config.renderer == "fast":
            self.renderer = FastRenderer(scene, config.camera, labels=labels)
        else:
            self.renderer = MeshRenderer.from_scene(scene, config.camera, labels=labels)
        self.hints = HintFinder(scene, config.camera, config.hints, labels=labels)

    @classmethod
    def load(cls, path: str | os.PathLike[str], config: SimConfig) -> SceneAssets:
        """The assets of a saved scene (its ``.json``); SignnavError if it is missing or corrupt."""
        path = Path(path)
        scene = load_scene(path)
        try:
            return cls(scene, config)
        except (KeyError, TypeError, ValueError) as error:
            raise SignnavError(
                f"{path}: the scene cannot be simulated ({type(error).__name__}: {error})"
            ) from error

    @property
    def scene_id(self) -> str:
        return self.scene.scene_id


def oracle_step_count(episode: Episode, motion: MotionConfig | None = None) -> int:
    """The actions the oracle needs to follow ``episode``'s reference path: a forward step per
    ``forward_step`` of its length, a turn per ``turn_angle`` of its heading changes (the start heading
    included), and STOP."""
    motion = motion or MotionConfig()
    path = np.asarray(episode.reference_path, dtype=np.float64)[:, :2]
    legs = np.diff(path, axis=0)
    legs = legs[np.linalg.norm(legs, axis=1) > 1e-9]
    if len(legs) == 0:
        return 1
    headings = np.concatenate([[episode.start_heading], np.arctan2(legs[:, 1], legs[:, 0])])
    turning = np.abs(np.angle(np.exp(1j * np.diff(headings)))).sum()
    forward = float(np.linalg.norm(legs, axis=1).sum()) / motion.forward_step
    return int(math.ceil(forward) + math.ceil(turning / motion.turn_angle) + 1)


def episode_step_limit(episode: Episode, config: SimConfig) -> int:
    """The step limit of ``episode``: ``config.max_steps`` (VLN-CE's 500 by default), raised to
    ``config.step_limit_factor`` times the oracle's action count for an episode whose oracle needs more than a
    third of it (long horizons)."""
    if not config.step_limit_factor:
        return config.max_steps
    needed = config.step_limit_factor * oracle_step_count(episode, config.motion)
    return max(config.max_steps, int(math.ceil(needed)))


@dataclass
class StepOutcome:
    """What one action did. ``reward`` is the geodesic progress towards the goal (m), minus ``SLACK_REWARD``
    a step, plus ``SUCCESS_REWARD`` for a STOP within the goal radius (as VLN-CE's RL baselines)."""

    collided: bool
    stopped: bool
    truncated: bool
    reward: float = 0.0


class Simulator:
    """One agent running one episode at a time.

    Args:
        config: the simulated robot.
        fields: a cache of goals' geodesic fields shared across episodes (one is made if not given).
    """

    def __init__(self, config: SimConfig | None = None, fields: GoalFieldCache | None = None) -> None:
        self.config = config or SimConfig()
        self.fields = fields if fields is not None else GoalFieldCache()
        self.assets: SceneAssets | None = None
        self.episode: Episode | None = None
        self.pose = Pose2(0.0, 0.0, 0.0)
        self.steps = 0
        self.max_steps = self.config.max_steps
        self.collided = False
        self.stopped = False
        self.path: list[np.ndarray] = []
        self._oracle: Oracle | None = None
        self._rng = np.random.default_rng(0)
        self._frame: tuple[np.ndarray, np.ndarray, Hint] | None = None
        self._distance = math.inf

    # -- episode ---------------------------------------------------------------------------------------------

    def reset(self, assets: SceneAssets, episode: Episode, rng: np.random.Generator | None = None) -> None:
        """Put the agent at ``episode``'s start in ``assets``' scene; ``rng`` draws all noise of the
        episode."""
        if assets.scene_id != episode.scene_id:
            raise ValueError(
                f"episode {episode.episode_id} is in scene {episode.scene_id}, not {assets.scene_id}"
            )
        self.assets = assets
        self.episode = episode
        self._rng = rng if rng is not None else np.random.default_rng(0)
        x, y = float(episode.start_position[0]), float(episode.start_position[1])
        self.pose = Pose2(x, y, float(episode.start_heading))
        self.steps = 0
        self.max_steps = episode_step_limit(episode, self.config)
        self.collided = False
        self.stopped = False
        self.path = [np.array([x, y])]
        goal = np.asarray(episode.goal.position, dtype=np.float64)[:2]
        goal_field = self.fields.field(assets.scene_id, assets.grid, goal)
        self._oracle = Oracle(
            assets.grid,
            goal,
            episode.reference_path,
            self.config.oracle,
            self.config.motion,
            field=goal_field,
        )
        self._frame = None
        self._distance = self._oracle.distance_to_goal(self.pose.position)

    def step(self, action: int) -> StepOutcome:
        """Apply one action (0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT)."""
        if self.assets is None:
            raise RuntimeError("Simulator.step called before reset")
        if self.stopped:
            raise RuntimeError("the episode has ended (STOP was called); reset first")
        action = int(action)
        if action not in (0, 1, 2, 3):
            raise ValueError(
                f"action must be 0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT or 3 TURN_RIGHT, got {action}"
            )
        self.steps += 1
        if action == Action.STOP:
            self.stopped = True
            self.collided = False
        else:
            result = step(self.assets.grid, self.pose, action, self.config.motion, self._rng)
            self.pose, self.collided = result.pose, result.collided
            if action == Action.MOVE_FORWARD and np.any(self.path[-1] != result.pose.position):
                self.path.append(result.pose.position)
        self._frame = None
        previous, self._distance = self._distance, self._oracle.distance_to_goal(self.pose.position)
        reward = SLACK_REWARD
        if math.isfinite(previous) and math.isfinite(self._distance):
            reward += previous - self._distance
        if self.succeeded():
            reward += SUCCESS_REWARD
        truncated = self.steps >= self.max_steps and not self.stopped
        return StepOutcome(self.collided, self.stopped, truncated, reward)

    @property
    def ended(self) -> bool:
        """STOP was called or the step limit reached."""
        return self.stopped or self.steps >= self.max_steps

    # -- what the agent sees ---------------------------------------------------------------------------------

    def frame(self) -> tuple[np.ndarray, np.ndarray, Hint]:
        """(rgb (H, W, 3) uint8, depth (H, W) float32, hint) at the current pose, rendered once per pose."""
        if self._frame is None:
            assert self.assets is not None
            rgb, depth = self.assets.renderer.render(self.pose_array())
            self.set_frame(rgb, depth)
        assert self._frame is not None
        return self._frame

    def set_frame(self, rgb: np.ndarray, depth: np.ndarray) -> None:
        """Take ``rgb`` and ``depth`` rendered elsewhere (a batch) at the current pose; find the hint, add
        noise."""
        assert self.assets is not None and self.episode is not None
        pose = self.pose_array()
        place = self.episode.goal.place
        hint = self.assets.hints.find(pose, place, depth, self.assets.renderer, self._rng, rgb=rgb)
        if self.config.depth_noise:
            noise = self._rng.normal(1.0, self.config.depth_noise, depth.shape).astype(np.float32)
            depth = np.clip(depth * noise, 0.0, self.config.camera.max_depth)
        self._frame = (rgb, depth, hint)

    def pose_array(self) -> np.ndarray:
        """The agent's pose as (x, y, heading)."""
        return np.array([self.pose.x, self.pose.y, self.pose.heading])

    # -- what the simulator knows ----------------------------------------------------------------------------

    def distance_to_goal(self) -> float:
        """Geodesic distance (m) from the agent to the goal."""
        assert self._oracle is not None
        return self._distance

    def distance_to_path(self) -> float:
        """Euclidean distance (m) from the agent to the episode's reference path."""
        assert self._oracle is not None
        return self._oracle.distance_to_path(self.pose.position)

    def oracle_action(self) -> int:
        """The expert's action at the current pose."""
        assert self._oracle is not None
        return int(self._oracle.action(self.pose))

    def oracle_alternative(self) -> int:
        """The expert's second opinion at the current pose (:meth:`~signnav.sim.oracle.Oracle.alternative`):
        an action as good as :meth:`oracle_action`'s at most steps where the two differ."""
        assert self._oracle is not None
        return int(self._oracle.alternative(self.pose))

    def oracle_actions(self) -> tuple[int, int]:
        """:meth:`oracle_action` and :meth:`oracle_alternative` at the current pose, weighed once."""
        assert self._oracle is not None
        action, alternative = self._oracle.actions(self.pose)
        return int(action), int(alternative)

    def succeeded(self) -> bool:
        """STOP was called within the goal radius (Euclidean, as the paper's SR)."""
        assert self.episode is not None
        goal = np.asarray(self.episode.goal.position[:2])
        return self.stopped and float(np.linalg.norm(self.pose.position - goal)) <= self.episode.goal.radius

    def info(self) -> dict[str, Any]:
        """Where the agent is and what the oracle would do: the environment's ``info`` (with ``success`` once
        the episode has ended)."""
        assert self.episode is not None
        distance = self.distance_to_goal()
        info = {
            "position": np.array([self.pose.x, self.pose.y, 0.0]),
            "heading": float(self.pose.heading),
            "goal_position": np.asarray(self.episode.goal.position, dtype=np.float64),
            "distance_to_goal": distance if math.isfinite(distance) else float("inf"),
            "oracle_action": self.oracle_action(),
            "collided": bool(self.collided),
            "episode_id": int(self.episode.episode_id),
            "scene_id": self.episode.scene_id,
            "steps": int(self.steps),
            "max_steps": int(self.max_steps),
            "destination": self.episode.goal.place,
        }
        if self.ended:
            info["success"] = self.succeeded()
        return info
