"""Episode sequences for imitation learning, and their collection by following the expert (teacher forcing).

An :class:`EpisodeSequence` is one episode as it was run: at every step t the observation o_t, the oracle's
action a*_t at that state (the training target), the action a_t executed there, and the action a_{t-1}
executed before it (``START_ACTION``, 4, at the first step). The last step is the one whose action ended
the episode (STOP), or the last before the step limit (``info["max_steps"]``).

Collection runs the episodes of one scene together, in lockstep: every step, the frames of all the chunk's
running agents are rendered in one batched call (:meth:`~signnav.sim.render_fast.FastRenderer.render_batch`),
and a policy (for DAgger, :mod:`signnav.training.dagger`) sees all of them at once. Chunks of episodes of one
scene (:func:`signnav.runs.parallel.scene_chunks`) go to ``workers`` processes
(:func:`~signnav.runs.parallel.map_chunks`), each of which keeps its scene loaded between chunks. An episode's
arrays depend only on the dataset, the simulator configuration, the seed and the episode, not on the chunk it
ran in or the worker.

    sequences = collect_expert("runs/lsi", "train", ids, sim_config(width=64, crop_size=32), workers=2)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from signnav.env.data import Dataset
from signnav.episodes.format import Episode
from signnav.errors import SignnavError
from signnav.observation import DTYPES, OBSERVATION_KEYS, Observation
from signnav.runs.parallel import map_chunks, scene_chunks
from signnav.runs.rollout import episode_seed
from signnav.sim.oracle import GoalFieldCache
from signnav.sim.render_fast import FastRenderer
from signnav.sim.simulator import SceneAssets, SimConfig, Simulator

START_ACTION = 4  # the "previous action" of an episode's first step: none yet
CHUNK_EPISODES = 16
STORED_DTYPES: dict[str, np.dtype] = {
    "rgb": np.dtype(np.uint8),
    "depth": np.dtype(np.float16),  # metres; 8 mm steps at 10 m, half the bytes of float32
    "hint": np.dtype(np.uint8),
    "hint_box": np.dtype(np.float32),
    "hint_visible": np.dtype(np.uint8),
}
ACTION_KEYS: tuple[str, ...] = ("oracle_actions", "actions", "previous_actions", "oracle_alternatives")


@dataclass(frozen=True, eq=False)
class EpisodeSequence:
    """One episode's steps, T of them.

    Attributes:
        episode_id, scene_id: which episode.
        rgb: (T, H, W, 3) uint8.
        depth: (T, H, W, 1) float16, metres along the optical axis.
        hint: (T, c, c, 3) uint8, the hint crop (black where none is visible).
        hint_box: (T, 5) float32, the paper's box feature (zeros where no hint).
        hint_visible: (T,) uint8, 1 where a hint is read.
        oracle_actions: (T,) uint8, the expert's action at each step's state (the target).
        actions: (T,) uint8, the action executed at each step.
        previous_actions: (T,) uint8, the action executed before each step; ``START_ACTION`` first.
        oracle_alternatives: (T,) uint8, the expert's second opinion at each step's state
            (:meth:`~signnav.sim.oracle.Oracle.alternative`), which training may also count as right; the
            same as ``oracle_actions`` if not given (sequences collected before it was recorded).
    """

    episode_id: int
    scene_id: str
    rgb: np.ndarray
    depth: np.ndarray
    hint: np.ndarray
    hint_box: np.ndarray
    hint_visible: np.ndarray
    oracle_actions: np.ndarray
    actions: np.ndarray
    previous_actions: np.ndarray
    oracle_alternatives: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.oracle_alternatives is None:
            object.__setattr__(self, "oracle_alternatives", np.array(self.oracle_actions, copy=True))
        length = len(self.actions)
        for key in (*OBSERVATION_KEYS, *ACTION_KEYS):
            value = getattr(self, key)
            if len(value) != length:
                raise ValueError(f"EpisodeSequence.{key} has {len(value)} steps, actions have {length}")

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """The per-step arrays by name (observation keys, then ``ACTION_KEYS``)."""
        return {key: getattr(self, key) for key in (*OBSERVATION_KEYS, *ACTION_KEYS)}

    def observation(self, t: int) -> Observation:
        """Step t's observation as the environment gives it (depth float32, ``hint_visible`` int64)."""
        return {key: np.asarray(getattr(self, key)[t], DTYPES[key]) for key in OBSERVATION_KEYS}

    def same_as(self, other: EpisodeSequence) -> bool:
        """Whether both hold the same episode with equal arrays."""
        return (self.episode_id, self.scene_id) == (other.episode_id, other.scene_id) and all(
            a.dtype == b.dtype and np.array_equal(a, b)
            for a, b in zip(self.arrays.values(), other.arrays.values(), strict=True)
        )


@runtime_checkable
class Policy(Protocol):
    """What DAgger runs: a policy over n agents stepping together (the n episodes of a chunk)."""

    def reset(self, n_envs: int) -> None:
        """Start n new episodes (clear any history)."""

    def act(self, observations: Observation, previous_actions: np.ndarray) -> np.ndarray:
        """(n,) actions in 0..3 for a batch of n observations (:func:`signnav.observation.stack`'s layout)
        and the (n,) actions executed before them (``START_ACTION`` at an episode's first step). An agent
        whose episode has ended is given its last observation again; its action is not used."""


@runtime_checkable
class AgentPolicy(Protocol):
    """What DAgger runs when the deployed agent collects (:class:`~signnav.agents.start.StartAgent`): one
    episode at a time, with the behaviours around the model it has on a robot."""

    model_saw_frame: bool  # the frame the last act() was given went into the model's history
    handed_over: bool  # the rest of the episode is another agent's (the model is not run again)

    def reset(self, destination: str, seed: int | None = None) -> None:
        """Start an episode towards ``destination``."""

    def act(self, observation: Observation) -> int:
        """The action for one observation (the environment's layout)."""

    def executed(self, action: int) -> None:
        """``action``, not the one :meth:`act` returned, was carried out."""


@dataclass(frozen=True)
class CollectJob:
    """One chunk of episodes of one scene to run (picklable: it goes to a worker process).

    Attributes:
        data: the dataset folder.
        split: the split the episodes are in.
        episode_ids: the episodes, all of one scene.
        sim: the simulated robot.
        seed: the run's seed; with each episode it seeds the episode's noise and draws
            (:func:`signnav.runs.rollout.episode_seed`).
        beta: the probability that a step executes the oracle's action rather than the policy's.
        policy_factory: makes the policy in the worker, once per chunk (not at all when beta is 1); None
            runs the oracle alone (beta must be 1).
        off_path_m: an episode ends (as at its step limit) after the step that takes the agent more than
            this many metres from the reference path (None: never); the step that did is the last one kept.
        agent: ``policy_factory`` makes a deployed agent, not a batched policy (:class:`AgentPolicy`):
            the episodes run one at a time as ``signnav eval`` runs them, and only the frames that went into
            the model's history are recorded, up to the hand-over (see :func:`run_agent_episode`).
    """

    data: str
    split: str
    episode_ids: tuple[int, ...]
    sim: SimConfig
    seed: int = 0
    beta: float = 1.0
    policy_factory: Callable[[], Policy] | Callable[[], AgentPolicy] | None = None
    off_path_m: float | None = None
    agent: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.beta <= 1.0:
            raise SignnavError(f"beta must be in [0, 1], got {self.beta}")
        if self.off_path_m is not None and not self.off_path_m > 0.0:
            raise SignnavError(f"off_path_m must be > 0 m or None, got {self.off_path_m}")
        if self.policy_factory is None and self.beta < 1.0:
            raise SignnavError(f"beta {self.beta} < 1 needs a policy_factory")
        if self.agent and self.policy_factory is None:
            raise SignnavError("a collection by an agent needs a policy_factory")


def collect_expert(
    data: str | os.PathLike[str],
    split: str,
    episode_ids: Sequence[int],
    sim: SimConfig,
    workers: int = 1,
    seed: int = 0,
    ray: str | None = None,
) -> list[EpisodeSequence]:
    """The episodes ``episode_ids`` of ``split``, run by the oracle (teacher forcing), in the order given.

    ``workers`` processes (or a Ray cluster: ``ray``, as :func:`~signnav.runs.parallel.map_chunks`) run
    chunks of one scene each; with ``workers == 1`` they run in this process, with its thread settings (set
    numba's and torch's thread counts before, see :func:`~signnav.runs.parallel.one_thread_per_worker`)."""
    stream = iter_sequences(data, split, episode_ids, sim, workers=workers, seed=seed, ray=ray)
    return in_order(stream, episode_ids)


def iter_sequences(
    data: str | os.PathLike[str],
    split: str,
    episode_ids: Sequence[int],
    sim: SimConfig,
    workers: int = 1,
    seed: int = 0,
    beta: float = 1.0,
    policy_factory: Callable[[], Policy] | None = None,
    ray: str | None = None,
    chunk_episodes: int = CHUNK_EPISODES,
    off_path_m: float | None = None,
    agent: bool = False,
) -> Iterator[EpisodeSequence]:
    """The sequences of ``episode_ids`` as their chunks finish (in no fixed order when ``workers > 1``), so
    that a long collection can go to a :class:`~signnav.training.store.FrameStore` chunk by chunk;
    ``off_path_m`` and ``agent``: as :class:`CollectJob`'s (with ``agent``, an episode the model saw no
    frame of is left out)."""
    dataset = Dataset(data, max_scenes=1)
    by_id = {e.episode_id: e for e in dataset.episodes(split)}
    missing = [i for i in episode_ids if i not in by_id]
    if missing:
        raise SignnavError(f"split {split!r} has no episode with id {missing[0]!r}")
    if len(set(episode_ids)) != len(episode_ids):
        raise SignnavError("episode_ids has repeats")
    chunks = scene_chunks([by_id[i] for i in episode_ids], size=chunk_episodes)
    jobs = [
        CollectJob(
            str(Path(data)), split, tuple(ids), sim, int(seed), float(beta), policy_factory, off_path_m, agent
        )
        for ids in chunks
    ]
    yield from map_chunks(collect_chunk, jobs, workers=workers, ray=ray)


def in_order(sequences: Iterator[EpisodeSequence], episode_ids: Sequence[int]) -> list[EpisodeSequence]:
    """The sequences in the order of ``episode_ids``."""
    by_id = {s.episode_id: s for s in sequences}
    return [by_id[i] for i in episode_ids]


_WORKER: dict[str, Any] = {}


def collect_chunk(job: CollectJob) -> list[EpisodeSequence]:
    """Run the episodes of ``job`` together (see the module) and return their sequences, in its order."""
    dataset, fields = _worker_state(job.data)
    by_id = {e.episode_id: e for e in dataset.episodes(job.split)}
    episodes = [by_id[i] for i in job.episode_ids]
    scenes = {e.scene_id for e in episodes}
    if len(scenes) != 1:
        raise SignnavError(f"a collection chunk holds episodes of one scene, got {sorted(scenes)}")
    assets = dataset.assets(episodes[0].scene_id, job.sim)
    if job.agent:
        agent = job.policy_factory()  # type: ignore[misc]
        sequences = []
        for episode, mixer in zip(episodes, _mixing_rngs(job.seed, episodes), strict=True):
            recorder = _Recorder()
            run_agent_episode(
                Simulator(job.sim, fields),
                assets,
                episode,
                agent,
                recorder,
                mixer,
                job.beta,
                job.seed,
                job.off_path_m,
            )
            if recorder.steps["actions"]:
                sequences.append(recorder.sequence(episode))
        return sequences
    sims = []
    for episode in episodes:
        sim = Simulator(job.sim, fields)
        sim.reset(assets, episode, np.random.default_rng(episode_seed(job.seed, episode)))
        sims.append(sim)
    use_policy = job.policy_factory is not None and job.beta < 1.0
    policy = job.policy_factory() if use_policy else None  # type: ignore[misc]
    if policy is not None:
        policy.reset(len(sims))
    recorders = [_Recorder() for _ in sims]
    mixers = _mixing_rngs(job.seed, episodes)
    _run_lockstep(sims, assets, recorders, policy, mixers, job.beta, job.off_path_m)
    return [r.sequence(e) for r, e in zip(recorders, episodes, strict=True)]


def _run_lockstep(
    sims: list[Simulator],
    assets: SceneAssets,
    recorders: list[_Recorder],
    policy: Policy | None,
    mixers: list[np.random.Generator],
    beta: float,
    off_path_m: float | None = None,
) -> None:
    """Step every simulator until its episode ends (or, with ``off_path_m``, until it is that far from the
    reference path); each step executes the oracle's action with probability ``beta`` (one draw of the
    episode's ``mixer``), the policy's otherwise."""
    n = len(sims)
    previous = np.full(n, START_ACTION, dtype=np.int64)
    running = np.ones(n, dtype=bool)
    shown: Observation | None = None
    while running.any():
        live = np.flatnonzero(running)
        observations = _observe([sims[i] for i in live], assets)
        pairs = [sims[i].oracle_actions() for i in live]
        oracle = np.array([pair[0] for pair in pairs], dtype=np.int64)
        alternative = [pair[1] for pair in pairs]
        executed = oracle
        if policy is not None:
            shown = _show(shown, observations, live, n)
            chosen = _policy_actions(policy, shown, previous.copy(), n)[live]
            draws = np.array([mixers[i].random() for i in live])
            executed = np.where(draws < beta, oracle, chosen)
        for k, i in enumerate(live):
            recorders[i].add(
                {key: v[k] for key, v in observations.items()},
                oracle[k],
                alternative[k],
                executed[k],
                previous[i],
            )
            outcome = sims[i].step(int(executed[k]))
            previous[i] = executed[k]
            strayed = off_path_m is not None and sims[i].distance_to_path() > off_path_m
            running[i] = not (outcome.stopped or outcome.truncated or strayed)


def run_agent_episode(
    sim: Simulator,
    assets: SceneAssets,
    episode: Episode,
    agent: AgentPolicy,
    recorder: _Recorder,
    mixer: np.random.Generator,
    beta: float,
    seed: int = 0,
    off_path_m: float | None = None,
) -> None:
    """Run ``episode`` with the deployed ``agent`` as ``signnav eval`` would (the same episode seed for the
    simulator and the agent), recording the steps whose frame went into the model's history: from the
    model's first frame (after a look for a sign, or the rule agent's exploring, before the first hint) to the
    hand-over, when the episode ends. At each recorded step the oracle's action is the target, and is the
    one executed with probability ``beta`` (the agent is told); the model's first recorded step has
    ``START_ACTION`` before it, as its history has. The episode also ends at STOP, at the step limit, and
    with ``off_path_m`` as :class:`CollectJob` says (also while the rule agent explores, before the model's
    first frame). Beta applies to the model's frames only: at beta 1 the steps before the first hint are
    still the agent's."""
    this_seed = episode_seed(seed, episode)
    sim.reset(assets, episode, np.random.default_rng(this_seed))
    agent.reset(episode.goal.place, seed=this_seed)
    previous = START_ACTION
    while True:
        observation = {key: value[0] for key, value in _observe([sim], assets).items()}
        action = int(agent.act(observation))
        if agent.handed_over:
            return
        if agent.model_saw_frame:
            oracle, alternative = sim.oracle_actions()
            if mixer.random() < beta and int(oracle) != action:
                action = int(oracle)
                agent.executed(action)
            recorder.add(observation, int(oracle), int(alternative), action, previous)
            previous = action
        outcome = sim.step(action)
        strayed = off_path_m is not None and sim.distance_to_path() > off_path_m
        if outcome.stopped or outcome.truncated or strayed:
            return


def _observe(sims: list[Simulator], assets: SceneAssets) -> Observation:
    """The observations of simulators in one scene, their frames rendered in one batched call."""
    if isinstance(assets.renderer, FastRenderer):
        frames, depths = assets.renderer.render_batch(np.stack([s.pose_array() for s in sims]))
        for k, sim in enumerate(sims):
            sim.set_frame(frames[k], depths[k])
    seen = [sim.frame() for sim in sims]
    return {
        "rgb": np.stack([rgb for rgb, _, _ in seen]),
        "depth": np.stack([depth for _, depth, _ in seen])[..., None],
        "hint": np.stack([hint.crop for _, _, hint in seen]),
        "hint_box": np.stack([hint.feature for _, _, hint in seen]).astype(np.float32),
        "hint_visible": np.array([int(hint.visible) for _, _, hint in seen], dtype=np.int64),
    }


def _show(shown: Observation | None, observations: Observation, live: np.ndarray, n: int) -> Observation:
    """The batch the policy sees: every agent's latest observation (an ended agent keeps its last)."""
    if shown is None:
        return {key: value.copy() for key, value in observations.items()}
    for key, value in observations.items():
        shown[key][live] = value
    assert len(shown["rgb"]) == n
    return shown


def _policy_actions(policy: Policy, shown: Observation, previous: np.ndarray, n: int) -> np.ndarray:
    actions = np.asarray(policy.act(shown, previous)).reshape(-1)
    if actions.shape != (n,) or not np.issubdtype(actions.dtype, np.integer):
        raise SignnavError(f"the policy must give {n} integer actions, got {actions.dtype} {actions.shape}")
    if not np.all((actions >= 0) & (actions <= 3)):
        raise SignnavError(f"the policy's actions must be in 0..3, got {actions.tolist()}")
    return actions.astype(np.int64)


def _mixing_rngs(seed: int, episodes: list[Episode]) -> list[np.random.Generator]:
    """Per episode, the generator of its expert-or-policy draws: apart from the simulator's noise."""
    return [np.random.default_rng([episode_seed(seed, e), 1]) for e in episodes]


def _worker_state(data: str) -> tuple[Dataset, GoalFieldCache]:
    """This process's dataset and goal-field cache, kept between chunks (a scene loads once per worker)."""
    if _WORKER.get("data") != data:
        _WORKER.update(data=data, dataset=Dataset(data, max_scenes=2), fields=GoalFieldCache())
    return _WORKER["dataset"], _WORKER["fields"]


class _Recorder:
    """One episode's steps as they come, stacked into an :class:`EpisodeSequence` at the end."""

    def __init__(self) -> None:
        self.steps: dict[str, list[Any]] = {key: [] for key in (*OBSERVATION_KEYS, *ACTION_KEYS)}

    def add(
        self, observation: Observation, oracle: int, alternative: int, executed: int, previous: int
    ) -> None:
        for key in OBSERVATION_KEYS:
            self.steps[key].append(observation[key])
        self.steps["oracle_actions"].append(oracle)
        self.steps["oracle_alternatives"].append(alternative)
        self.steps["actions"].append(executed)
        self.steps["previous_actions"].append(previous)

    def sequence(self, episode: Episode) -> EpisodeSequence:
        arrays = {key: np.asarray(np.stack(self.steps[key]), STORED_DTYPES[key]) for key in OBSERVATION_KEYS}
        for key in ACTION_KEYS:
            arrays[key] = np.asarray(self.steps[key], dtype=np.uint8)
        return EpisodeSequence(episode.episode_id, episode.scene_id, **arrays)
