"""DAgger (Ross, Gordon and Bagnell 2011): collect the states the learner visits, labelled by the expert.

At iteration i the episodes run with a mixture of the two: at every step the executed action is the oracle's
with probability ``beta(i)`` and the policy's otherwise, and the oracle's action at the state reached is
recorded as the target. Iteration 0 (beta 1) is teacher forcing; the data of all iterations is aggregated
(a :class:`~signnav.training.store.FrameStore` holds them under one tag each).

The policy is anything with ``reset(n_envs)`` and ``act(observations, previous_actions) -> (n,) actions``
(:class:`~signnav.training.data.Policy`), made in each worker by ``policy_factory()``: a picklable callable,
such as a small dataclass holding a checkpoint's path, so that the model loads once per chunk in the worker
that runs it. Workers run numba and torch with one thread each
(:func:`signnav.runs.parallel.one_thread_per_worker`).

    for i in range(1, 11):
        store.add(
            collect_dagger(data, "train", ids, sim, LoadStart(checkpoint), beta(i), seed=i), f"dagger-{i}"
        )
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

from signnav.errors import SignnavError
from signnav.sim.simulator import SimConfig
from signnav.training.data import EpisodeSequence, Policy, in_order, iter_sequences


def beta(iteration: int, p: float = 0.75) -> float:
    """The probability of executing the expert's action at DAgger iteration ``iteration``: ``p ** iteration``
    (1 at iteration 0, teacher forcing; VLN-CE's schedule with p = 0.75)."""
    if isinstance(iteration, bool) or not isinstance(iteration, int) or iteration < 0:
        raise ValueError(f"a DAgger iteration is an integer >= 0, got {iteration!r}")
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"p must be in [0, 1], got {p}")
    return float(p**iteration)


def collect_dagger(
    data: str | os.PathLike[str],
    split: str,
    episode_ids: Sequence[int],
    sim: SimConfig,
    policy_factory: Callable[[], Policy],
    beta: float,
    seed: int = 0,
    workers: int = 1,
    ray: str | None = None,
    off_path_m: float | None = None,
) -> list[EpisodeSequence]:
    """The episodes ``episode_ids`` run by the mixture of oracle and policy (see the module), in the order
    given. Each sequence's ``oracle_actions`` are the expert's at every visited state, ``actions`` what was
    executed. The draws come from a generator per episode (seeded by ``seed`` and the episode, as
    :func:`signnav.runs.rollout.episode_seed`), so the same inputs give the same sequences whatever the
    workers. An episode ends at STOP or at its step limit (``info["max_steps"]``), or with ``off_path_m``
    after the step that takes the agent more than that many metres from the reference path. With
    ``workers == 1`` the policy runs in this process beside the renderer: set torch's and numba's thread
    counts first (left to their defaults, the two pools fight over the cores)."""
    if not callable(policy_factory):
        raise SignnavError(f"policy_factory must be callable, got {type(policy_factory).__name__}")
    stream = iter_sequences(
        data,
        split,
        episode_ids,
        sim,
        workers=workers,
        seed=seed,
        beta=beta,
        policy_factory=policy_factory,
        ray=ray,
        off_path_m=off_path_m,
    )
    return in_order(stream, episode_ids)
